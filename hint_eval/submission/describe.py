"""What a submission must contain, from the schema and (when it is installed) the release.

``hint-eval describe`` prints this; docs/evaluation.md embeds :func:`columns_markdown`, and a
test checks the two agree, so nobody has to guess the format.
"""

from __future__ import annotations

from pathlib import Path

from hint_data.errors import DataError
from hint_data.registry import DEFAULT_VERSION
from hint_eval.submission.checks import expected_phrase
from hint_eval.submission.reading import row_schema, schema_version
from hint_eval.submission.testset import TestSet, load_testset


def columns_markdown() -> str:
    """The submission columns as a Markdown table (column, type, rule, meaning), straight from the schema."""
    schema = row_schema()
    lines = ["| column | type | rule | meaning |", "|---|---|---|---|"]
    for name, rule in schema["properties"].items():
        lines.append(f"| `{name}` | {rule['type']} | {expected_phrase(name, rule)} | {rule['description']} |")
    return "\n".join(lines)


def row_counts(testset: TestSet) -> dict[str, int]:
    """Rows of a complete submission and of a trigger-frames-only one, over every noise level the release offers."""
    levels = len(testset.noise_levels)
    trigger_frames = len(testset.triggers.drop_duplicates(["code", "frame"]))
    return {
        "episodes": testset.n_episodes,
        "noise_levels": levels,
        "frames_per_noise": testset.complete_rows,
        "complete": testset.complete_rows * levels,
        "trigger_frames_per_noise": trigger_frames,
        "minimum": trigger_frames * levels,
    }


def describe(data: str | Path | None = DEFAULT_VERSION) -> str:
    """The submission format as plain text, with row counts and a real example if ``data`` is installed."""
    schema = row_schema()
    names = list(schema["properties"])
    out = [
        f"A HINT-Bench submission (schema version {schema_version()}) is one table, .csv, .csv.gz or .parquet, with "
        "one row per test frame and noise level, plus an optional meta.json beside it "
        "(schemas/submission-meta.schema.json; model, modality, dataset_version are required there).",
        "",
        "Columns (all required, no others):",
    ]
    width = max(len(n) for n in names) + 2
    for name, rule in schema["properties"].items():
        out.append(f"  {name:<{width}}{expected_phrase(name, rule):<34}{rule['description']}")
    out += ["", "Table rules:"]
    for key, rule in schema["x-hint"].items():
        if isinstance(rule, dict) and "description" in rule and key != "description":
            out.append(f"  - {rule['description']}")
    out.append(f"  - The prediction is the {schema['x-hint']['prediction']}.")
    testset = None
    if data is not None:
        try:
            testset = load_testset(data)
        except DataError as exc:
            out += ["", f"Dataset {data}: not available here, so no row counts ({str(exc).split('. ')[0]}). "
                    f"Run 'hint-data get {data}' and describe again."]
    header = ",".join(names)
    if testset is not None and testset.every_frame:
        counts = row_counts(testset)
        levels = ", ".join(f"{s:g}" for s in testset.noise_levels)
        out += [
            "",
            f"Dataset {testset.version} (public export, labels hidden): {counts['episodes']} test episodes, "
            f"{counts['frames_per_noise']:,} frames per noise level, noise levels {levels}.",
            "  A submission to the hidden-label board must cover every frame of every test episode at each noise "
            f"level it submits: {counts['frames_per_noise']:,} rows per noise level, {counts['complete']:,} for all "
            "of them (there is no trigger table to pick frames from; a noise level may be left out as a whole).",
            "  Scoring needs the private bundle the host keeps; 'hint-eval validate FILE --data <this export>' "
            "checks a file before you submit it.",
        ]
        eid = testset.episodes[0]
        rows = [f"{eid},0,0.0,0.1,0.7,0.2", f"{eid},1,0.0,0.05,0.9,0.05"]
    elif testset is not None:
        counts = row_counts(testset)
        levels = ", ".join(f"{s:g}" for s in testset.noise_levels)
        out += [
            "",
            f"Dataset {testset.version}: {counts['episodes']} test episodes, {counts['frames_per_noise']:,} frames per "
            f"noise level, noise levels {levels}.",
            f"  complete submission (every frame; needed for MTCP): {counts['complete']:,} rows",
            f"  smallest valid submission (trigger frames only; accuracy and F1, MTCP missing): "
            f"{counts['minimum']:,} rows ({counts['trigger_frames_per_noise']:,} per noise level)",
            "  A noise level may be left out as a whole; it is then reported as missing.",
        ]
        trig = testset.triggers.iloc[0]
        eid, f0 = trig["episode_id"], int(trig["frame"])
        rows = [f"{eid},{f0},0.0,0.1,0.7,0.2", f"{eid},{f0 + 1},0.0,0.05,0.9,0.05"]
    else:
        rows = [",".join(str(ex[n]) for n in names) for ex in schema["examples"][:2]]
    out += ["", "Example (three lines):", header, *rows, "",
            "hint_eval.write_submission(df_or_arrays, path, meta=...) writes a valid file from model outputs; "
            "'hint-eval validate FILE' checks one."]
    return "\n".join(out)
