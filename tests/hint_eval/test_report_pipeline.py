"""The real pipeline into the report and the leaderboard: ``hint-eval run`` output on the fake release.

One baseline (geo, a heuristic whose quick fit takes a moment) is run with devices cpu and gpu,
so the summary CSV, its JSON twin (with the absent GPU, on a machine without one), the
``submissions/<model>/`` entry and its meta.json are the runner's own, not a test's imitation.
"""

from __future__ import annotations

import pytest

from hint_eval.leaderboard.output import write_leaderboard
from hint_eval.leaderboard.ranking import build_leaderboard
from hint_eval.models.latency import gpu_available
from hint_eval.report.build import build_report

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def runner_output(fake_release, tmp_path_factory):
    from hint_eval.models.train import train_models
    from hint_eval.run.runner import run

    tmp = tmp_path_factory.mktemp("run")
    train_models(["geo"], data=fake_release, out=tmp / "weights", quick=True, progress=False, echo=lambda s: None)
    run(["geo"], data=fake_release, devices=["cpu", "gpu"], out=tmp / "summary.csv", submissions=tmp / "subs",
        latency_runs=20, latency_warmup=2, bootstrap=50, weights={"geo": tmp / "weights" / "geo"},
        echo=lambda s: None, progress=False)
    return tmp


def test_report_of_a_runner_summary(runner_output, tmp_path):
    out = build_report(runner_output / "summary.csv", tmp_path / "rep")
    table1 = (out.out_dir / "table1.md").read_text()
    geo = next(line for line in table1.splitlines() if line.startswith("| geo |"))
    cpu, gpu = (cell.strip() for cell in geo.strip("|").split("|")[4:6])
    assert float(cpu.split()[0]) > 0
    if not gpu_available()[0]:
        assert gpu.startswith("n/a (")
        assert "gpu absent when measured" in table1  # the runner's reason from the JSON twin
    table2 = (out.out_dir / "table2.md").read_text()
    assert "| geo | " in table2 and " [" in table2  # numbers with intervals
    comparison = (out.out_dir / "comparison.md").read_text()
    assert "| geo | accuracy (%) | reference, sigma 0 | 58.2 |" in comparison


def test_leaderboard_of_the_runner_submissions(runner_output, fake_release, tmp_path):
    board = build_leaderboard(runner_output / "subs", data=fake_release, bootstrap=50)
    assert [s.entry.name for s in board.standings] == ["geo"] and not board.rejected
    geo = board.standings[0]
    assert geo.rank == 1 and geo.latency_source == "measured"
    assert geo.meta.modality == "lidar" and geo.meta.trainable is False and geo.meta.hardware
    out = write_leaderboard(board, tmp_path / "lb")
    assert (out.out_dir / "index.html").read_text().count('<tr class="entry') == 1
    assert "measured" in (out.out_dir / "leaderboard.md").read_text()
