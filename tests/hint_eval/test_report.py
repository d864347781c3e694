"""hint-eval report: the paper's tables with intervals and n/a footnotes, figures, the side-by-side, errors."""

from __future__ import annotations

import csv
import importlib.util
import io
import json

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner

from hint_eval.cli import cli
from hint_eval.errors import ReportError
from hint_eval.report.build import NO_CONFUSION_NOTE, NO_FIGURES_NOTE, NO_RELIABILITY_NOTE, build_report
from hint_eval.report.data import SUMMARY_COLUMNS, Estimate, Summary, check_summary, read_summary
from hint_eval.report.meta import latency_source, merge_meta, meta_from_json, registry_meta
from hint_eval.report.paper import comparisons, paper_model, paper_results, ranking_checks
from hint_eval.report.synthetic import synthetic_rows, synthetic_summary
from hint_eval.report.tables import ColumnSpec, ModelMeta, format_cell, table1, table2, table3
from tests.stubs import UniformModel, registered

PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture
def summary_csv(tmp_path):
    return synthetic_summary(tmp_path / "summary.csv")


@pytest.fixture
def summary(summary_csv):
    return Summary.from_csv(summary_csv)


def _rows(table) -> dict[str, list[str]]:
    md = table.to_markdown().splitlines()
    out = {}
    for line in md:
        cells = [c.strip() for c in line.strip("|").split("|")]
        if line.startswith("| ") and cells[0] in ("geo", "lstm", "fusion"):
            out[cells[0]] = cells[1:]
    return out


def test_format_cell_shows_interval_plain_value_or_na():
    spec = ColumnSpec("accuracy", "Acc", digits=1, scale=100.0)
    assert format_cell(Estimate(0.823, 0.791, 0.85), spec) == "82.3 [79.1, 85.0]"
    assert format_cell(Estimate(0.823), spec) == "82.3"
    assert format_cell(None, spec) == "n/a"


def test_table2_has_paper_layout_with_intervals_and_footnoted_na(summary):
    table = table2(summary)
    header = [c.header for c in table.columns]
    assert header[:4] == ["Acc (%)", "Prec (%)", "Rec (%)", "F1 (%)"]
    assert header[4:] == [f"MTCP {r} m (s)" for r in (1, 2, 3, 4, 5)]
    rows = _rows(table)
    assert list(rows) == ["geo", "lstm", "fusion"]
    assert rows["fusion"][0] == "89.4 [86.4, 92.4]"
    assert rows["fusion"][4] == "n/a (a)"  # fusion has no MTCP at 1 m in the fixture
    assert "(a) MTCP missing" in table.to_markdown()
    assert rows["geo"][4] == "3.98 [3.78, 4.18]"


def test_table_csv_keeps_numbers_and_leaves_missing_cells_empty(summary):
    records = list(csv.DictReader(io.StringIO(table2(summary).to_csv())))
    fusion = next(r for r in records if r["model"] == "fusion")
    assert float(fusion["accuracy"]) == pytest.approx(89.4)
    assert float(fusion["accuracy_ci_low"]) == pytest.approx(86.4)
    assert fusion["mtcp_1m"] == "" and fusion["mtcp_1m_ci_low"] == ""
    assert float(fusion["mtcp_3m"]) == pytest.approx(6 - 4 * 0.894 + 0.9)


def test_table1_latency_missing_gpu_is_na_and_metadata_fills_columns(summary):
    meta = {"geo": ModelMeta(modality="lidar", architecture="Dot-product heuristic", trainable=False,
                             latency_source={"cpu": "self-reported"})}
    rows = _rows(table1(summary, meta))
    assert rows["geo"][:3] == ["LiDAR", "Dot-product heuristic", "No"]
    assert rows["geo"][3] == "0.010 (b)"  # self-reported footnote
    assert rows["lstm"][4].startswith("n/a")
    assert rows["lstm"][:3] == ["", "", ""]
    md = table1(summary, meta).to_markdown()
    assert "self-reported" in md and "not measured on this device" in md and "Blank modality" in md


def test_table3_noise_columns_and_missing_noise_level(summary):
    table = table3(summary)
    assert [c.header for c in table.columns][-3:] == ["Acc sigma=0 (%)", "Acc sigma=0.05 (%)", "Acc sigma=0.1 (%)"]
    rows = _rows(table)
    assert rows["lstm"][-1].startswith("n/a")  # lstm does not cover sigma 0.1
    assert rows["geo"][-1] == "46.0 [43.0, 49.0]"


def test_build_report_writes_tables_figures_and_comparison(summary_csv, tmp_path):
    out = build_report(summary_csv, tmp_path / "rep")
    names = {p.relative_to(out.out_dir).as_posix() for p in out.files}
    for stem in ("table1", "table2", "table3", "comparison"):
        assert {f"{stem}.md", f"{stem}.csv"} <= names
    figures = {"accuracy_vs_distance.png", "accuracy_vs_time.png", "mtcp.png", "accuracy_vs_noise.png"}
    assert {f"figures/{f}" for f in figures} <= names
    for f in figures:
        data = (out.out_dir / "figures" / f).read_bytes()
        assert data.startswith(PNG) and len(data) > 10_000
    assert "figures/confusion.png" not in names
    report = (out.out_dir / "report.md").read_text()
    assert NO_CONFUSION_NOTE in report
    assert "![" in report and "figures/mtcp.png" in report
    assert "## Our numbers against the paper's" in report
    assert not list(out.out_dir.rglob("*.tmp"))


def test_without_the_figures_extra_the_report_is_its_tables_and_says_how_to_draw_figures(summary_csv, tmp_path,
                                                                                         monkeypatch):
    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "matplotlib" else real(name, *a))
    out = build_report(summary_csv, tmp_path / "rep")
    names = {p.relative_to(out.out_dir).as_posix() for p in out.files}
    assert {"table1.md", "table2.csv", "table3.md", "comparison.md", "report.md"} <= names
    assert not any(n.startswith("figures/") for n in names) and out.figures == {}
    report = (out.out_dir / "report.md").read_text()
    assert NO_FIGURES_NOTE in report and "pip install 'hint-bench[figures]'" in report
    assert NO_CONFUSION_NOTE not in report and NO_RELIABILITY_NOTE not in report  # figures' own notes: moot
    assert "![" not in report


def test_build_report_draws_confusions_when_given(summary_csv, tmp_path):
    conf = {"geo": np.array([[5, 1, 0], [0, 6, 0], [1, 1, 4]])}
    out = build_report(summary_csv, tmp_path / "rep", confusions=conf)
    assert (out.out_dir / "figures" / "confusion.png").read_bytes().startswith(PNG)
    assert NO_CONFUSION_NOTE not in (out.out_dir / "report.md").read_text()


def test_comparison_verdicts_against_paper(summary):
    by_key = {(c.model, c.quantity, c.condition): c for c in comparisons(summary)}
    acc = by_key[("geo", "accuracy", "reference, sigma 0")]
    assert acc.paper == 58.2 and acc.verdict == "within"  # ours 58.0 [55.0, 61.0]
    assert by_key[("geo", "mtcp", "spatial 1 m")].verdict == "paper above"  # ours 3.98 [3.78, 4.18] vs 4.85
    assert by_key[("fusion", "mtcp", "spatial 1 m")].verdict == "missing"
    assert by_key[("lstm", "latency_ms_mean", "gpu")].verdict == "missing"
    assert by_key[("geo", "latency_ms_mean", "cpu")].verdict == "ratio"
    acc_rank = next(r for r in ranking_checks(summary) if r.quantity.startswith("accuracy (reference)"))
    assert acc_rank.ours == ["fusion", "lstm", "geo"] and acc_rank.same and acc_rank.tau == 1.0


def test_comparison_with_no_paper_models_says_so(tmp_path):
    df = pd.DataFrame(synthetic_rows())
    df["model"] = df["model"].map({"geo": "mine", "lstm": "yours", "fusion": "theirs"})
    out = build_report(df, tmp_path / "rep")
    assert "nothing to compare" in (out.out_dir / "comparison.md").read_text()


def test_paper_results_are_consistent_and_aliases_resolve():
    paper = paper_results()
    assert set(paper["models"]) == {"geo", "trans", "lstm", "stgcnn", "simlpe", "fusion"}
    for model in paper["models"]:
        # Table 3's sigma 0 column repeats Table 2's accuracy in the paper
        assert paper["table3_noise_accuracy_percent"][model]["0.0"] == paper["table2_reference_percent"][model][
            "accuracy"]
    assert paper["table2_reference_percent"]["fusion"]["accuracy"] == 89.4
    assert paper["table1_latency_ms"]["geo"]["gpu"] == 0.005
    assert paper_model("fuse") == "fusion" and paper_model("tran") == "trans" and paper_model("mine") is None


@pytest.mark.parametrize(
    ("edit", "words"),
    [
        (lambda df: df.drop(columns=["ci_low"]), ["ci_low", "missing"]),
        (lambda df: df.assign(trigger_type=["bogus", *list(df["trigger_type"][1:])]), ["line 2", "bogus"]),
        (lambda df: df.assign(value=["abc", *list(df["value"][1:])]), ["line 2", "value", "'abc'"]),
        (lambda df: df.iloc[0:0], ["no rows"]),
    ],
    ids=["missing-column", "bad-trigger-type", "non-numeric-value", "empty"],
)
def test_bad_summary_gets_a_message_naming_the_problem(tmp_path, edit, words):
    path = tmp_path / "bad.csv"
    edit(pd.DataFrame(synthetic_rows(), columns=list(SUMMARY_COLUMNS)).astype(object)).to_csv(path, index=False)
    with pytest.raises(ReportError) as err:
        read_summary(path)
    message = str(err.value)
    assert str(path) in message and "Expected the long-form summary CSV" in message
    for word in words:
        assert word in message


def test_cli_report_writes_and_reports_errors(summary_csv, tmp_path):
    runner = CliRunner()
    ok = runner.invoke(cli, ["report", str(summary_csv), "--out", str(tmp_path / "rep"), "--no-registry"])
    assert ok.exit_code == 0, ok.output
    assert (tmp_path / "rep" / "report.md").is_file() and "report.md" in ok.output
    missing = runner.invoke(cli, ["report", str(tmp_path / "nope.csv"), "--out", str(tmp_path / "x")])
    assert missing.exit_code == 1 and "does not exist" in missing.output
    assert "Traceback" not in missing.output
    usage = runner.invoke(cli, ["report", str(summary_csv)])
    assert usage.exit_code == 2 and "--out" in usage.output


def test_meta_from_json_marks_latency_sources_and_merges():
    meta = meta_from_json({"model": "m", "modality": "both", "dataset_version": "1.0", "parameters": 12,
                           "latency": [{"device": "cpu", "mean_ms": 1.0, "measured_by": "hint-eval run"},
                                       {"device": "cuda:0", "mean_ms": 0.1, "measured_by": "me"}]})
    assert meta.latency_source == {"cpu": "measured", "gpu": "self-reported"}
    assert meta.parameters == 12 and meta.trainable is None
    assert latency_source(None) == "self-reported"
    merged = merge_meta({"m": meta}, {"m": ModelMeta(modality="lidar", architecture="LSTM", trainable=True)})
    assert merged["m"].modality == "both" and merged["m"].architecture == "LSTM" and merged["m"].trainable is True


def test_registry_meta_reads_registered_plugin_and_skips_unknown():

    class FakeHeuristic(UniformModel):
        """Tiny heuristic for a test.

        More text that is not the architecture line.
        """

        name, modality = "fake-report-model", "skeleton"

    with registered(FakeHeuristic):
        found = registry_meta(["fake-report-model", "not-registered"])
    assert set(found) == {"fake-report-model"}
    meta = found["fake-report-model"]
    assert (meta.modality, meta.architecture, meta.trainable) == ("skeleton", "Tiny heuristic for a test", False)


def test_json_twin_explains_absent_gpu_and_marks_self_reported_latency(summary_csv):
    twin = {"absent_devices": {"lstm/gpu": "no CUDA device on this machine"},
            "results": [{"model": "geo", "trigger_type": "all", "device": "cpu", "metric": "latency_ms_mean",
                         "source": "self-reported", "note": "self-reported in meta.json"}]}
    summary_csv.with_suffix(".json").write_text(json.dumps(twin))
    md = table1(Summary.from_csv(summary_csv)).to_markdown()
    rows = {line.split("|")[1].strip(): line for line in md.splitlines() if line.startswith("| ")}
    assert "n/a (" in rows["lstm"].split("|")[-2]
    assert "gpu absent when measured: no CUDA device on this machine" in md
    assert "self-reported in the submission's meta.json" in md and "0.010 (" in rows["geo"]


def test_report_from_scored_submission_gives_the_scorers_reason_for_missing_mtcp(fake_release, tmp_path):
    import hint_eval

    triggers = pd.read_parquet(fake_release / "test/triggers.parquet")
    frames = triggers[["episode_id", "frame"]].drop_duplicates()
    sub = pd.concat([frames.assign(noise=s) for s in (0.0, 0.05, 0.1)], ignore_index=True)
    sub["p_adversarial"], sub["p_collaborative"], sub["p_neutral"] = 0.2, 0.5, 0.3
    results = hint_eval.score(sub, data=fake_release, bootstrap=50, model="triggers-only")
    csv_path = results.write(tmp_path / "summary.csv")
    out = build_report(csv_path, tmp_path / "rep")
    table2_md = (out.out_dir / "table2.md").read_text()
    assert "n/a (a)" in table2_md and "lack predictions" in table2_md  # the scorer's own note, not 0
    row = next(line for line in table2_md.splitlines() if line.startswith("| triggers-only"))
    assert " 0.00 " not in row


def test_the_same_cell_twice_is_refused_not_merged(tmp_path):
    df = pd.DataFrame(synthetic_rows(), columns=list(SUMMARY_COLUMNS))
    twice = pd.concat([df, df.iloc[[0]].assign(value=0.1)], ignore_index=True)
    path = tmp_path / "twice.csv"
    twice.to_csv(path, index=False)
    with pytest.raises(ReportError, match=r"lines 2 and \d+ are the same cell \(model 'geo'"):
        read_summary(path)
    empty_beside = pd.concat([df, df.iloc[[0]].assign(value=np.nan)], ignore_index=True)
    assert len(Summary(check_summary(empty_beside)).df) == len(df) + 1  # an empty duplicate is harmless


def test_report_names_models_without_a_confusion_matrix(summary_csv, tmp_path):
    out = build_report(summary_csv, tmp_path / "rep", confusions={"geo": np.eye(3)})
    assert any("No confusion matrix for lstm, fusion" in n for n in out.notes)
    none = build_report(summary_csv, tmp_path / "rep2", confusions={})
    assert "figures/confusion.png" not in {p.relative_to(none.out_dir).as_posix() for p in none.files}
    assert any("No confusion matrix for geo, lstm, fusion" in n for n in none.notes)

def test_synthetic_summary_reads_back_with_empty_trigger_values(tmp_path):
    path = synthetic_summary(tmp_path / "summary.csv")
    text = path.read_text().splitlines()
    assert text[0] == ",".join(SUMMARY_COLUMNS)
    assert any(line.startswith("geo,reference,,0.0,,accuracy,") for line in text)
    df = read_summary(path)
    assert set(df["trigger_type"]) == {"reference", "spatial", "temporal", "all"}
    summary = Summary(df)
    assert summary.models() == ["geo", "lstm", "fusion"]
    assert summary.get("fusion", "mtcp", "spatial", 1) is None
    assert summary.latency("lstm", "gpu") is None
    assert summary.latency("geo", "cuda:0").value == 0.005
