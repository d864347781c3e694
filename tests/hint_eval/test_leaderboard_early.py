"""The early-recognition leaderboard (every version but 1.0): ranking score, paired shared ranks, columns, stamps."""

from __future__ import annotations

import csv
import io

import numpy as np
import pandas as pd
import pytest

from hint_eval.leaderboard.output import leaderboard_csv, leaderboard_markdown
from hint_eval.leaderboard.ranking import EARLY_RANKING, PAPER_RANKING, rank_entries, ranking_for
from hint_eval.scoring.metrics import accuracy_auc
from hint_eval.scoring.results import STAMP_COLUMNS
from tests.hint_eval.report_fixtures import FakeResults, entry

SPATIAL, TEMPORAL = (1, 2, 3, 4, 5), (1, 3, 5, 7, 9)


def _curve_results(model: str, p_by_value: dict[tuple[str, int], float], episodes: int = 80, seed: int = 0,
                   noise_levels=(0.0,)) -> FakeResults:
    """Snapshots at every spatial and temporal value; each correct with probability ``p_by_value``."""
    rng = np.random.default_rng(seed)
    snaps, rows = [], []
    for noise in noise_levels:
        for e in range(episodes):
            for ttype, values in (("spatial", SPATIAL), ("temporal", TEMPORAL)):
                for v in values:
                    ok = bool(rng.random() < p_by_value[(ttype, v)])
                    snaps.append({"episode_id": f"e{e:03d}", "trigger_type": ttype, "trigger_value": v,
                                  "noise": noise, "label": 0, "pred": 0 if ok else 1, "correct": ok})
        sp = pd.DataFrame(snaps)
        ref = sp[(sp["noise"] == noise) & (((sp["trigger_type"] == "spatial") & (sp["trigger_value"] == 3))
                                           | ((sp["trigger_type"] == "temporal") & (sp["trigger_value"] == 5)))]
        rows.append({"model": model, "trigger_type": "reference", "trigger_value": np.nan, "noise": noise,
                     "device": "", "metric": "accuracy", "value": float(ref["correct"].mean()), "ci_low": np.nan,
                     "ci_high": np.nan, "n": len(ref)})
    return FakeResults(pd.DataFrame(rows), pd.DataFrame(snaps))


def _flat(p: float) -> dict[tuple[str, int], float]:
    return {(t, v): p for t, vs in (("spatial", SPATIAL), ("temporal", TEMPORAL)) for v in vs}


def _early_riser() -> dict[tuple[str, int], float]:
    """Right early and everywhere except the reference cells (3 m, 5 s), where it is weak."""
    p = _flat(0.9)
    p[("spatial", 3)] = p[("temporal", 5)] = 0.4
    return p


def test_only_version_1_0_keeps_the_papers_ranking():
    assert ranking_for("1.0") is PAPER_RANKING
    for version in ("2.0", "2.1", "3.0", "mini", "fake"):
        assert ranking_for(version) is EARLY_RANKING
    assert [m.key for m in EARLY_RANKING.metrics] == ["early_score", "accuracy", "commit_hm_tau_area", "mtcp_3m",
                                                      "noise_drop", "latency_cpu_ms"]


def test_early_score_ranks_differently_from_reference_accuracy(tmp_path):
    riser = _curve_results("riser", _early_riser(), seed=1)
    steady = _curve_results("steady", _flat(0.7), seed=2)
    entries = [entry(tmp_path, "riser", riser), entry(tmp_path, "steady", steady)]
    early = rank_entries(entries, "2.0", bootstrap=300, seed=0)
    assert [s.entry.name for s in early.standings] == ["riser", "steady"]
    assert early.standings[1].vs_above.separable and early.standings[1].rank == 2
    paper = rank_entries(entries, "1.0", bootstrap=300, seed=0)
    assert [s.entry.name for s in paper.standings] == ["steady", "riser"]
    # the score is the mean of the two normalized areas, computed here by hand
    sp = riser.snapshot_predictions
    acc = sp.groupby(["trigger_type", "trigger_value"])["correct"].mean()
    by_hand = (accuracy_auc(np.array(SPATIAL), acc["spatial"].to_numpy())
               + accuracy_auc(np.array(TEMPORAL), acc["temporal"].to_numpy())) / 2
    score = early.standings[0].scores["early_score"]
    assert score.value == pytest.approx(float(by_hand)) and score.ci_low < score.value < score.ci_high


def test_inseparable_early_scores_share_a_rank_and_missing_sigma0_is_unranked(tmp_path):
    a = _curve_results("a", _flat(0.8), seed=3)
    b = FakeResults(a.summary.assign(model="b"), a.snapshot_predictions.copy())
    b.snapshot_predictions.loc[0, "correct"] = not b.snapshot_predictions.loc[0, "correct"]  # one snapshot apart
    low = _curve_results("low", _flat(0.4), seed=4)
    no0 = _curve_results("no0", _flat(0.9), seed=5, noise_levels=(0.05,))
    board = rank_entries([entry(tmp_path, n, r) for n, r in (("a", a), ("b", b), ("low", low), ("no0", no0))],
                         "2.0", bootstrap=300, seed=0)
    got = [(s.entry.name, s.rank, s.shared) for s in board.standings]
    assert {got[0][0], got[1][0]} == {"a", "b"} and got[0][1:] == (1, True) and got[1][1:] == (1, True)
    assert got[2] == ("low", 3, False) and got[3] == ("no0", None, False)
    assert "early recognition" in board.standings[3].entry.reason and "noise 0" in board.standings[3].entry.reason
    md = leaderboard_markdown(board)
    assert "Ranked by the early-recognition score" in md and "Confident commit HM (%)" in md and "Accuracy (%)" in md
    assert md.count("| =1 |") == 2


def test_end_to_end_board_on_a_non_paper_version(fake_board, fake_site):
    board = fake_board
    assert board.ranking is EARLY_RANKING  # the fake release's version is "fake"
    for s in board.standings:
        res = s.entry.results
        mean = (res.value("accuracy_auc", "spatial", None, 0.0) + res.value("accuracy_auc", "temporal", None, 0.0)) / 2
        assert s.scores["early_score"].value == pytest.approx(mean)
        assert s.scores["commit_hm_tau_area"].value == pytest.approx(
            res.value("commit_hm_tau_area", "episode", None, 0.0))
    scores = [s.scores["early_score"].value for s in board.standings if s.rank is not None]
    assert scores == sorted(scores, reverse=True)
    out = fake_site
    rows = list(csv.DictReader(io.StringIO(leaderboard_csv(board))))
    assert {r["ranked_by"] for r in rows} == {"early_score"}
    for column in STAMP_COLUMNS:
        assert rows[0][column], column
    assert rows[0]["dataset_version"] == "fake" and len(rows[0]["manifest_sha256"]) == 64
    summary = pd.read_csv(out.out_dir / "summary.csv")
    assert set(STAMP_COLUMNS) <= set(summary.columns) and set(summary["dataset_version"]) == {"fake"}
    page = (out.out_dir / "index.html").read_text()
    assert "early-recognition score" in page and "manifest sha256" in page
