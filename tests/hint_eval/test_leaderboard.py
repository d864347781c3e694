"""hint-eval leaderboard: entries, rejections, ranking with paired bootstrap and shared ranks, outputs."""

from __future__ import annotations

import csv
import html
import importlib.util
import io
import json
import re

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner

from hint_eval.cli import cli
from hint_eval.errors import ReportError
from hint_eval.leaderboard.output import leaderboard_csv, leaderboard_markdown, write_leaderboard
from hint_eval.leaderboard.ranking import (
    METRICS,
    bootstrap_weights,
    build_leaderboard,
    discover_entries,
    paired_bootstrap,
    rank_entries,
    reference_correct,
)
from tests.hint_eval.report_fixtures import FakeResults, entry

# ---- small synthetic results (no release needed) ----------------------------------------------------------------


def _fake_results(model: str, correct: np.ndarray, noise_levels=(0.0,)) -> FakeResults:
    """``correct`` (episodes, 2): outcome of the 3 m and 5 s snapshots of each episode."""
    rows, snaps = [], []
    for noise in noise_levels:
        for e in range(correct.shape[0]):
            for k, (ttype, tval) in enumerate((("spatial", 3), ("temporal", 5))):
                snaps.append({"episode_id": f"e{e:03d}", "trigger_type": ttype, "trigger_value": tval, "noise": noise,
                              "label": 0, "pred": 0 if correct[e, k] else 1, "correct": bool(correct[e, k])})
        acc = float(correct.mean())
        rows.append({"model": model, "trigger_type": "reference", "trigger_value": np.nan, "noise": noise,
                     "device": "", "metric": "accuracy", "value": acc, "ci_low": acc - 0.05, "ci_high": acc + 0.05,
                     "n": correct.size})
    return FakeResults(pd.DataFrame(rows), pd.DataFrame(snaps))


def _outcomes(p: float, seed: int, episodes: int = 60) -> np.ndarray:
    return np.random.default_rng(seed).random((episodes, 2)) < p


def test_every_metric_declares_a_direction():
    assert {m.key: m.direction for m in METRICS} == {
        "accuracy": "higher", "f1": "higher", "mtcp_3m": "lower", "noise_drop": "lower", "latency_cpu_ms": "lower"}


def test_paired_bootstrap_separates_clear_gap_and_not_identical_entries():
    good, bad = _outcomes(0.95, 0), _outcomes(0.40, 1)
    g = reference_correct(_fake_results("g", good).snapshot_predictions)
    b = reference_correct(_fake_results("b", bad).snapshot_predictions)
    episodes = sorted(g.index)
    w = bootstrap_weights(len(episodes), 500, seed=0)
    assert w.shape == (500, len(episodes)) and (w.sum(axis=1) == len(episodes)).all()
    clear = paired_bootstrap(g, b, w, episodes)
    assert clear.separable and clear.ci_low > 0.3 and clear.p_not_better == 0.0
    same = paired_bootstrap(g, g, w, episodes)
    assert same.diff == 0 and not same.separable
    again = paired_bootstrap(g, b, bootstrap_weights(len(episodes), 500, seed=0), episodes)
    assert (again.ci_low, again.ci_high) == (clear.ci_low, clear.ci_high)  # seeded


def test_pairing_uses_the_same_episodes_for_both_entries():
    # b is a copy of a with one snapshot flipped: paired, the difference is tiny and its interval narrow;
    # unpaired resampling would give an interval as wide as the accuracies' own.
    a = _outcomes(0.7, 3, episodes=80)
    b = a.copy()
    b[0, 0] = not b[0, 0]
    ta = reference_correct(_fake_results("a", a).snapshot_predictions)
    tb = reference_correct(_fake_results("b", b).snapshot_predictions)
    episodes = sorted(ta.index)
    cmp = paired_bootstrap(ta, tb, bootstrap_weights(len(episodes), 400, 0), episodes)
    assert abs(cmp.diff) == pytest.approx(1 / 160)
    assert cmp.ci_high - cmp.ci_low < 0.03


def test_rank_shares_rank_for_inseparable_neighbours_and_lists_unranked(tmp_path):
    top = _outcomes(0.95, 10)
    twin = top.copy()
    twin[:2, 0] = ~twin[:2, 0]  # two snapshots apart: not separable
    low = _outcomes(0.35, 12)
    entries = [
        entry(tmp_path, "twin", _fake_results("twin", twin)),
        entry(tmp_path, "low", _fake_results("low", low)),
        entry(tmp_path, "top", _fake_results("top", top)),
        entry(tmp_path, "no-sigma0", _fake_results("no-sigma0", top, noise_levels=(0.05,))),
        entry(tmp_path, "rejected", None).reject("because"),
    ]
    board = rank_entries(entries, "1.0", bootstrap=300, seed=0)
    order = [(s.entry.name, s.rank, s.shared) for s in board.standings]
    first_two = {order[0][0], order[1][0]}
    assert first_two == {"top", "twin"} and order[0][1:] == (1, True) and order[1][1:] == (1, True)
    assert order[2] == ("low", 3, False)
    assert order[3] == ("no-sigma0", None, False)
    assert board.standings[3].entry.status == "unranked" and "noise 0" in board.standings[3].entry.reason
    assert not board.standings[1].vs_above.separable and board.standings[2].vs_above.separable
    assert [e.name for e in board.rejected] == ["rejected"]
    md = leaderboard_markdown(board)
    assert md.count("| =1 |") == 2 and "| 3 | low |" in md and "| – | no-sigma0 |" in md


def test_discover_entries_rejects_structural_problems(tmp_path):
    root = tmp_path / "subs"
    (root / "empty").mkdir(parents=True)
    (root / "two").mkdir()
    (root / "two" / "a.csv").write_text("x\n")
    (root / "two" / "b.parquet").write_bytes(b"")
    (root / "nometa").mkdir()
    (root / "nometa" / "p.csv.gz").write_bytes(b"")
    (root / "badjson").mkdir()
    (root / "badjson" / "p.csv").write_text("x\n")
    (root / "badjson" / "meta.json").write_text("{not json")
    (root / "ok").mkdir()
    (root / "ok" / "p.parquet").write_bytes(b"")
    (root / "ok" / "meta.json").write_text(json.dumps({"model": "ok-model"}))
    entries = {e.folder.name: e for e in discover_entries(root)}
    assert "no predictions file" in entries["empty"].reason
    assert "2 predictions files" in entries["two"].reason
    assert "no meta.json" in entries["nometa"].reason
    assert "not valid JSON" in entries["badjson"].reason
    assert entries["ok"].status == "ranked" and entries["ok"].name == "ok-model"
    assert all(entries[k].status == "rejected" for k in ("empty", "two", "nometa", "badjson"))


def test_missing_or_empty_submissions_folder_is_an_error(tmp_path):
    with pytest.raises(ReportError, match="does not exist"):
        discover_entries(tmp_path / "nope")
    (tmp_path / "empty").mkdir()
    with pytest.raises(ReportError, match="no entry subfolders"):
        discover_entries(tmp_path / "empty")


# ---- end to end on the fake release ------------------------------------------------------------------------------


@pytest.fixture
def board_and_release(fake_board, fake_release, fake_entries):
    """The shared board of the fake entries (tests/hint_eval/conftest.py), its release and entries folder."""
    return fake_board, fake_release, fake_entries


@pytest.fixture
def site(fake_site):
    return fake_site


def test_end_to_end_ranks_valid_entries_and_rejects_invalid_ones(board_and_release):
    board, _, _ = board_and_release
    assert board.data == "fake"
    names = [s.entry.name for s in board.standings]
    assert names[0] == "oracle" and names[-1] == "random"
    ranks = {s.entry.name: s for s in board.standings}
    assert ranks["oracle"].rank == 1 and not ranks["oracle"].shared
    assert ranks["noisy"].rank == ranks["noisy-twin"].rank == 2 and ranks["noisy-twin"].shared
    assert ranks["random"].rank == 4
    rejected = {e.folder.name: e.reason for e in board.rejected}
    assert set(rejected) == {"invalid", "other-version"}
    assert "probabilities summing to 1" in rejected["invalid"] and "line 5" in rejected["invalid"]
    assert "'1.0'" in rejected["other-version"] and "'fake'" in rejected["other-version"]
    oracle = ranks["oracle"]
    assert oracle.scores["accuracy"].value > 0.9 and oracle.scores["accuracy"].has_interval
    assert oracle.scores["latency_cpu_ms"].value == pytest.approx(0.1) and oracle.latency_source == "measured"
    assert ranks["noisy"].latency_source == "self-reported"
    assert oracle.meta.code_url == "https://example.org/oracle" and oracle.meta.parameters == 1000


def test_outputs_md_csv_html_and_report(board_and_release, site):
    board, _, _ = board_and_release
    out = site
    for name in ("leaderboard.md", "leaderboard.csv", "index.html", "summary.csv", "report/report.md",
                 "report/figures/confusion.png"):
        assert (out.out_dir / name).is_file(), name
    rows = list(csv.DictReader(io.StringIO(leaderboard_csv(board))))
    assert [r["status"] for r in rows] == ["ranked"] * 4 + ["rejected"] * 2
    assert rows[1]["rank_shown"] == "=2" and rows[2]["rank_shown"] == "=2"
    assert float(rows[0]["accuracy_ci_low"]) <= float(rows[0]["accuracy"]) <= float(rows[0]["accuracy_ci_high"])
    assert rows[4]["reason"] and rows[5]["reason"]
    md = (out.out_dir / "leaderboard.md").read_text()
    assert "## Rejected entries" in md and "higher is better" in md and "lower is better" in md
    assert "toolkit version" in md and "dataset config digest " + "0" * 64 in md  # the fake release's digest
    page = (out.out_dir / "index.html").read_text()
    assert page.count('<tr class="entry') == 4
    assert page.count("data:image/png;base64,") == 7  # five report figures, the reliability diagrams, the Pareto front
    assert "Content-Security-Policy" in page and "default-src 'none'" in page


def test_without_the_figures_extra_the_page_says_why_it_has_no_figures(board_and_release, tmp_path, monkeypatch):
    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "matplotlib" else real(name, *a))
    out = write_leaderboard(board_and_release[0], tmp_path / "site")
    page = (out.out_dir / "index.html").read_text()
    assert page.count('<tr class="entry') == 4 and "data:image/png;base64," not in page
    assert "they need matplotlib, the 'figures' extra (pip install 'hint-bench[figures]')" in html.unescape(page)
    assert "No figures (no scored entries)" not in page


def test_page_makes_no_external_requests(site):
    page = (site.out_dir / "index.html").read_text()
    for attr in re.findall(r'\s(?:src|srcset|poster|data)="([^"]*)"', page):
        assert attr.startswith("data:"), attr
    assert "<link" not in page and "@import" not in page and "url(" not in page
    assert not re.search(r"<(?:iframe|object|embed)\b", page)
    assert not re.search(r"\b(?:fetch|XMLHttpRequest|WebSocket|EventSource)\b", page)
    hrefs = re.findall(r'href="([^"]*)"', page)
    assert hrefs and all(h.startswith("https://example.org/") for h in hrefs)  # only the entries' code links


def test_submission_text_is_escaped_in_the_page(tmp_path):
    hostile = entry(tmp_path, "x", _fake_results("<script>alert(1)</script>@ROWS@", _outcomes(0.8, 0)))
    hostile.meta["model"] = "<script>alert(1)</script>@ROWS@"
    hostile.meta["code_url"] = "javascript:alert(1)"
    from hint_eval.leaderboard.html import render_page

    page = render_page(rank_entries([hostile], "1.0", bootstrap=50))
    assert "<script>alert(1)" not in page and "&lt;script&gt;" in page
    assert "javascript:" not in page
    assert page.count('<tr class="entry') == 1


@pytest.mark.slow
def test_cli_leaderboard(board_and_release, tmp_path):
    _, release, root = board_and_release
    result = CliRunner().invoke(cli, ["leaderboard", str(root), "--out", str(tmp_path / "lb"), "--data",
                                      str(release), "--bootstrap", "100"])
    assert result.exit_code == 0, result.output
    assert "oracle" in result.output and "rejected" in result.output
    assert (tmp_path / "lb" / "index.html").is_file()
    missing = CliRunner().invoke(cli, ["leaderboard", str(tmp_path / "none"), "--out", str(tmp_path / "x")])
    assert missing.exit_code == 1 and "does not exist" in missing.output


@pytest.mark.slow
def test_cli_report_with_submissions_draws_confusions_and_fills_metadata(board_and_release, tmp_path):
    board, release, root = board_and_release
    summary = tmp_path / "summary.csv"
    board.summary.to_csv(summary, index=False)
    result = CliRunner().invoke(cli, ["report", str(summary), "--out", str(tmp_path / "rep"), "--submissions",
                                      str(root), "--data", str(release), "--bootstrap", "100", "--no-registry"])
    assert result.exit_code == 0, result.output
    assert (tmp_path / "rep" / "figures" / "confusion.png").is_file()
    table1 = (tmp_path / "rep" / "table1.md").read_text()
    assert "| oracle | LiDAR |" in table1 and "self-reported" in table1


@pytest.mark.slow
def test_report_summary_fills_metadata_from_the_entries_and_lists_the_skipped_ones(board_and_release, tmp_path):
    from hint_eval.leaderboard import report_summary

    board, release, root = board_and_release
    written = report_summary(board.summary, tmp_path / "rep", submissions=root, data=release, bootstrap=100,
                             registry=False)
    assert sorted(e.folder.name for e in written.skipped) == sorted(e.folder.name for e in board.rejected)
    assert written.skipped and tmp_path / "rep" / "figures" / "confusion.png" in written.output.files
    assert "| oracle | LiDAR |" in (tmp_path / "rep" / "table1.md").read_text()


def test_public_export_cannot_host_a_leaderboard(fake_release, tmp_path):
    import shutil

    public = tmp_path / "hint-fake"
    shutil.copytree(fake_release, public)
    manifest = json.loads((public / "manifest.json").read_text())
    (public / "manifest.json").write_text(json.dumps({**manifest, "public": True}))
    (tmp_path / "subs" / "a").mkdir(parents=True)
    with pytest.raises(ReportError, match="public export"):
        build_leaderboard(tmp_path / "subs", data=public)


def test_entries_naming_the_same_model_are_told_apart_by_folder(tmp_path):
    for folder in ("run-a", "run-b"):
        (tmp_path / folder).mkdir()
        (tmp_path / folder / "p.parquet").write_bytes(b"")
        (tmp_path / folder / "meta.json").write_text(json.dumps({"model": "same"}))
    assert sorted(e.name for e in discover_entries(tmp_path)) == ["same (run-a)", "same (run-b)"]


def test_board_with_only_rejected_entries_still_explains_itself(tmp_path):
    board = rank_entries([entry(tmp_path, "bad", None).reject("no meta.json: ...")], "1.0")
    out = write_leaderboard(board, tmp_path / "lb")
    names = {p.name for p in out.files}
    assert names == {"leaderboard.md", "leaderboard.csv", "index.html"}
    assert "(no scored entries)" in (out.out_dir / "leaderboard.md").read_text()
    page = (out.out_dir / "index.html").read_text()
    assert page.count('<tr class="entry') == 0 and '<tr class="rejected">' in page and "no meta.json" in page
