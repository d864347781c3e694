"""write_submission produces files that validate; it refuses bad rows or meta and then writes nothing."""

from __future__ import annotations

import json

import numpy as np
import pytest

import hint_eval
from hint_eval.errors import SubmissionError
from hint_eval.submission.reading import read_predictions
from tests.hint_eval.submission_utils import PROBA, predictions, release_facts


@pytest.fixture(scope="module")
def sub(fake_release):
    return predictions(release_facts(fake_release), "random")


@pytest.mark.parametrize("name", ["pred.csv", "pred.csv.gz", "pred.parquet"])
def test_written_files_validate_and_round_trip(fake_release, sub, tmp_path, name):
    path = hint_eval.write_submission(sub, tmp_path / name)
    report = hint_eval.validate(path, data=fake_release)
    assert report.rows == len(sub)
    back = read_predictions(path).table
    assert back.column_names == ["episode_id", "frame", "noise", *PROBA]
    np.testing.assert_array_equal(back.column("p_neutral").to_numpy(), sub["p_neutral"].to_numpy())
    assert not list(tmp_path.glob(".*tmp*"))


def test_arrays_with_a_proba_matrix_and_float32_noise(fake_release, sub, tmp_path):
    arrays = {
        "episode_id": sub["episode_id"].to_numpy(),
        "frame": sub["frame"].to_numpy(),
        "noise": sub["noise"].to_numpy(np.float32),  # 0.05 as float32 is snapped to the schema's 0.05
        "proba": sub[PROBA].to_numpy(np.float32).astype(np.float64),
    }
    path = hint_eval.write_submission(arrays, tmp_path / "p.csv")
    back = read_predictions(path).table
    assert set(back.column("noise").to_pylist()) == {0.0, 0.05, 0.1}
    assert hint_eval.validate(path, data=fake_release).rows == len(sub)


def test_meta_is_checked_and_written_beside(fake_release, sub, tmp_path):
    meta = {"model": "mine", "modality": "both", "dataset_version": "fake", "parameters": 10}
    path = hint_eval.write_submission(sub, tmp_path / "p.parquet", meta=meta)
    assert json.loads((tmp_path / "meta.json").read_text()) == meta
    assert hint_eval.validate(path, data=fake_release).meta == meta
    with pytest.raises(SubmissionError, match="parameters"):
        hint_eval.write_submission(sub, tmp_path / "q.csv", meta={**meta, "parameters": -1})
    assert not (tmp_path / "q.csv").exists()


def test_bad_rows_raise_and_write_nothing(sub, tmp_path):
    bad = sub.copy()
    bad.loc[4, "p_adversarial"] = 0.9
    with pytest.raises(SubmissionError, match="line 6, column p_adversarial"):
        hint_eval.write_submission(bad, tmp_path / "p.csv")
    with pytest.raises(SubmissionError, match=r"shape \(N, 3\)"):
        hint_eval.write_submission({**{c: sub[c] for c in ("episode_id", "frame", "noise")},
                                    "proba": np.zeros((len(sub), 2))}, tmp_path / "p.csv")
    with pytest.raises(SubmissionError, match=r"\.csv, \.csv\.gz or \.parquet"):
        hint_eval.write_submission(sub, tmp_path / "p.json")
    assert not list(tmp_path.iterdir())
