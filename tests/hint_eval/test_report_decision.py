"""The report's decision parts (issue 22): the commitment and cost tables, the Pareto front of accuracy against
earliness, and the scenario-slice tables (from the slices file or scored from the entries)."""

from __future__ import annotations

import importlib.util

import pytest

import hint_eval
from hint_eval.errors import ReportError
from hint_eval.report.build import NO_FIGURES_NOTE, build_report
from hint_eval.report.data import Summary
from hint_eval.report.decision import table_commit, table_cost
from hint_eval.report.figures import commitment_pareto, pareto_points
from tests.hint_eval.slice_utils import release_3_0_like
from tests.hint_eval.submission_utils import predictions, release_facts

PNG = b"\x89PNG"


@pytest.fixture(scope="module")
def release3(fake_release, tmp_path_factory):
    return release_3_0_like(fake_release, tmp_path_factory.mktemp("release3"))


@pytest.fixture(scope="module")
def scored(release3, tmp_path_factory):
    """The summary CSV of an oracle (top probability 0.8) scored with the speed slice."""
    facts = release_facts(release3)
    res = hint_eval.score(predictions(facts, "oracle"), data=release3, bootstrap=50, model="oracle", by=["speed"])
    return res.write(tmp_path_factory.mktemp("scored") / "oracle.csv")


def _cells(table, row: int) -> dict:
    return dict(zip([c.key for c in table.columns], table.rows[row][1], strict=True))


def test_commit_table_has_every_rule_and_the_area(scored):
    table = table_commit(Summary.from_csv(scored))
    assert [cells[0] for _, cells in table.rows] == ["5 equal", "tau 0.5", "tau 0.7", "tau 0.9", "area over tau"]
    plain, tau9, area = _cells(table, 0), _cells(table, 3), _cells(table, 4)
    assert plain["commit_hm"].value == pytest.approx(2 * 0.96 / 1.96)
    # a top probability of 0.8 never reaches 0.9: the fallback at 10 s, right but with earliness 0
    assert tau9["commit_accuracy"].value == 1.0 and tau9["commit_earliness"].value == 0.0
    assert area["commit_hm"].value == pytest.approx((3 * 2 * 0.96 / 1.96 + 0.0) / 4)
    assert "| oracle | area over tau |" in table.to_markdown()


def test_cost_table_reads_the_cost_hard_accuracy_and_flip_rate(scored):
    cells = _cells(table_cost(Summary.from_csv(scored)), 0)
    assert cells["avg_cost_alpha0.1"].value == pytest.approx(0.1 * 0.4)  # right at frame 4: 0.4 s of delay
    assert cells["avg_cost_area"].value == pytest.approx(0.4 * (0.001 + 0.02 + 0.1) / 4)
    assert cells["hard_episode"].value == 1.0 and cells["flip_rate"].value == 0.0


def test_pareto_front_keeps_the_non_dominated_rules():
    # (earliness, accuracy): the second is dominated by the first, the fourth equals the third
    points = [(0.9, 0.4), (0.8, 0.35), (0.5, 0.7), (0.5, 0.7), (0.1, 0.9), (0.0, 0.9)]
    assert pareto_points(points) == [0, 2, 4]


def test_pareto_figure_is_drawn_from_the_summary_and_skipped_without_commitment(scored, tmp_path):
    png = commitment_pareto(Summary.from_csv(scored))
    assert png is not None and png.startswith(PNG)
    from hint_eval.report.synthetic import synthetic_summary

    assert commitment_pareto(Summary.from_csv(synthetic_summary(tmp_path / "s.csv"))) is None


def test_report_shows_the_slices_file_and_refuses_a_slice_it_lacks(scored, tmp_path):
    out = build_report(scored, tmp_path / "rep")
    names = {p.relative_to(out.out_dir).as_posix() for p in out.files}
    assert {"table_commit.md", "table_cost.csv", "table_slice_speed.md", "figures/commitment_pareto.png"} <= names
    text = (out.out_dir / "table_slice_speed.md").read_text()
    assert "| oracle | slow |" in text and "| oracle | fast |" in text and "100.0 [100.0, 100.0]" in text
    with pytest.raises(ReportError) as err:
        build_report(scored, tmp_path / "rep2", by=["commitment"])
    assert "--by commitment" in str(err.value) and "hint-eval score SUBMISSION --by commitment" in str(err.value)
    assert "it has speed" in str(err.value) and not (tmp_path / "rep2").exists()


def test_report_without_matplotlib_says_so_and_keeps_the_decision_tables(scored, tmp_path, monkeypatch):
    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "matplotlib" else real(name, *a))
    out = build_report(scored, tmp_path / "rep")
    report = (out.out_dir / "report.md").read_text()
    assert NO_FIGURES_NOTE in report and "commitment_pareto" not in report
    assert "Commitment (sigma = 0)" in report and "Slice by speed" in report


def test_report_scores_the_entries_with_the_slices_asked_for(release3, tmp_path):
    from hint_eval.leaderboard.summary_report import report_summary
    from tests.hint_eval.report_fixtures import make_entries

    root = make_entries(release3, tmp_path / "entries")
    facts = release_facts(release3)
    summary = hint_eval.score(predictions(facts, "oracle"), data=release3, bootstrap=0, model="oracle").write(
        tmp_path / "s.csv")
    written = report_summary(summary, tmp_path / "rep", submissions=root, data=release3, bootstrap=20,
                             registry=False, by=["commitment"])
    text = (written.output.out_dir / "table_slice_commitment.md").read_text()
    assert "| oracle | early |" in text and "| oracle | late |" in text
    ranges = [line.split("|")[3].strip() for line in text.splitlines() if line.startswith("| oracle |")]
    assert ranges[0].startswith("<= ") and ranges[0].endswith(" s") and len(ranges) == 3
    assert 0 <= float(text.split("| oracle | early |")[1].split("|")[2].split()[0]) <= 100  # the reference accuracy


def test_cli_report_by_a_slice_the_summary_lacks_exits_1_with_the_fix(scored, tmp_path):
    from click.testing import CliRunner

    from hint_eval.cli import cli

    result = CliRunner().invoke(cli, ["report", str(scored), "--out", str(tmp_path / "rep"), "--no-registry",
                                      "--by", "pause"])
    assert result.exit_code == 1 and "Traceback" not in result.output
    assert "--by pause" in result.output and "hint-eval score SUBMISSION --by pause" in result.output
    ok = CliRunner().invoke(cli, ["report", str(scored), "--out", str(tmp_path / "rep"), "--no-registry",
                                  "--by", "speed"])
    assert ok.exit_code == 0, ok.output
    assert (tmp_path / "rep" / "table_slice_speed.md").is_file()
