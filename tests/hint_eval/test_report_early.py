"""The report's early-recognition table, the reliability diagrams and the AUC legends, from real scoring."""

from __future__ import annotations

import pandas as pd
import pytest

import hint_eval
from hint_eval.report.build import NO_RELIABILITY_NOTE, as_summary, build_report
from hint_eval.report.data import Summary
from hint_eval.report.figures import auc_label, reliability_diagrams
from hint_eval.report.tables import table_early
from tests.hint_eval.submission_utils import predictions, release_facts


@pytest.fixture(scope="module")
def scored(fake_release, tmp_path_factory):
    """Summary CSVs (with JSON twins) of an oracle on every frame and a constant model on trigger frames only."""
    facts = release_facts(fake_release)
    out = tmp_path_factory.mktemp("scored")
    oracle = hint_eval.score(predictions(facts, "oracle"), data=fake_release, bootstrap=50, model="oracle")
    sparse = predictions(facts, "oracle", frames="triggers", noise=(0.0,))
    sparse[["p_adversarial", "p_collaborative", "p_neutral"]] = [0.6, 0.2, 0.2]
    const = hint_eval.score(sparse, data=fake_release, bootstrap=50, model="sparse")
    a, b = oracle.write(out / "oracle.csv"), const.write(out / "sparse.csv")
    both = out / "both.csv"
    pd.concat([pd.read_csv(a), pd.read_csv(b)]).to_csv(both, index=False)
    return a, b, both, oracle


def _row(table, model, noise="0"):
    letters = table.to_markdown().splitlines()
    return next(line for line in letters if line.startswith(f"| {model} | {noise} |"))


def test_early_table_shows_the_oracles_numbers_and_missing_with_reasons(scored):
    a, b, _, _ = scored
    table = table_early(Summary.from_csv(a))
    assert len(table.rows) == 3  # one per noise level
    cells = dict(zip([c.key for c in table.columns], table.rows[0][1], strict=True))
    assert cells["accuracy_auc_spatial"].value == 1.0 and cells["commit_hm"].value == pytest.approx(2 * 0.96 / 1.96)
    assert cells["ece"].value == pytest.approx(0.2) and cells["stable_wrong_rate"].value == 0.0
    assert "| 100.0 [100.0, 100.0] |" in _row(table, "oracle")
    sparse = table_early(Summary.from_csv(b))
    assert len(sparse.rows) == 1 and "No row for sparse at sigma 0.05" in sparse.to_markdown()
    md = sparse.to_markdown()
    assert "first 10 s" in md and "n/a (" in md  # the scorer's note for the commitment metrics
    row = _row(sparse, "sparse")
    assert row.count("n/a") == 7  # 4 commitment + MTCP, never-correct, stable-wrong; never 0


def test_reliability_diagram_comes_from_the_json_twin_and_is_skipped_without_it(scored, tmp_path):
    a, _, _, oracle = scored
    summary = Summary.from_csv(a)
    n_reference = oracle.confusion("reference", None, 0.0).sum()
    bins = summary.reliability["oracle"]["0"]
    assert bins["count"][11] == n_reference and sum(bins["count"]) == n_reference  # all at 0.8: bin (0.733, 0.8]
    assert bins["accuracy"][11] == 1.0 and bins["confidence"][11] == pytest.approx(0.8)
    png = reliability_diagrams(summary)
    assert png is not None and png.startswith(b"\x89PNG")
    out = build_report(a, tmp_path / "rep")
    assert "reliability.png" in out.figures and NO_RELIABILITY_NOTE not in out.notes
    bare = tmp_path / "bare.csv"
    pd.read_csv(a).to_csv(bare, index=False)  # no twin beside it
    out = build_report(bare, tmp_path / "rep2")
    assert "reliability.png" not in out.figures and NO_RELIABILITY_NOTE in out.notes
    assert "table_early.md" in {p.name for p in out.files}


def test_accuracy_curves_carry_the_auc_in_the_legend(scored):
    _, _, both, _ = scored
    summary = as_summary(both)
    assert auc_label(summary, "oracle", "spatial") == "oracle (AUC 100.0 [100.0, 100.0])"
    assert auc_label(summary, "sparse", "temporal").startswith("sparse (AUC ")
    assert auc_label(summary, "sparse", "temporal", noise=0.1) == "sparse (AUC n/a)"


def test_report_page_names_what_each_model_was_scored_with(scored, tmp_path):
    _, _, both, _ = scored
    text = (build_report(both, tmp_path / "rep").out_dir / "report.md").read_text()
    assert "Scored with dataset version fake, manifest sha256 " in text and "bootstrap 50, seed 0" in text
    assert "(oracle, sparse)" in text  # one stamp shared by both models
