"""Write a versioned dataset release ``hint-<version>/`` (DESIGN.md section 5).

The release is built in a temporary sibling folder ``.hint-<version>.partial-<pid>``; every file
is written through a temporary name and recorded with its size and sha256; ``manifest.json`` is
written last and only then is the folder renamed to ``hint-<version>``. An interrupted or failed
run (Ctrl-C, full disk, a crash) removes its partial folder and never leaves a folder that looks
complete.
"""

from __future__ import annotations

import errno
import json
import os
import shutil
import sys
from pathlib import Path
from typing import Any

import numpy as np

import generator
import schemas
from generator.config import config_digest, load_world
from generator.errors import ConfigError, ReleaseError
from generator.release import tables
from generator.release.datacard import render_datacard
from generator.release.files import FileLog
from generator.release.simulate import (
    Recorder,
    behaviour_source,
    check_shipped_policies,
    make_chunks,
    preload_policies,
    run_chunks,
)
from generator.release.triggers import find_triggers, trigger_table
from generator.release.versions import (
    SEED_RULE,
    SPLIT_OFFSET,
    Preset,
    id_key_for,
    id_rule,
    preset,
    split_of,
)
from schemas.kit.atomic import write_bytes_atomically

LAYOUT = schemas.layout()
LABELS: tuple[str, ...] = tuple(LAYOUT["labels"])
NOISE_LEVELS: tuple[float, ...] = tuple(float(s) for s in LAYOUT["noise_levels"])
FILES = LAYOUT["files"]


def _identity(p: Preset, digest: str, recorder: Recorder | None, ids: dict[str, str]) -> dict[str, Any]:
    identity = {"format_version": LAYOUT["format_version"], "version": p.version,
                "generator_version": generator.__version__, "config_digest": digest,
                "behaviour": behaviour_source(recorder, p.config),
                "seeds": {"base": p.seed, "rule": SEED_RULE, "split_offset": dict(SPLIT_OFFSET)},
                "episodes_per_class": {"train": p.train_per_class, "test": p.test_per_class}}
    if ids["rule"] != "recipe":  # 1.0's manifest stays byte for byte what it was
        identity["ids"] = ids
    return identity


def _check_existing(final: Path, identity: dict[str, Any]) -> bool:
    """True if ``final`` already holds this very release; raise if it holds something else."""
    if not final.exists():
        return False
    manifest_path = final / FILES["manifest"]
    if not manifest_path.is_file():
        if final.is_dir() and not any(final.iterdir()):
            final.rmdir()
            return False
        raise ReleaseError(f"{final} exists but is not a complete release (no manifest.json). Expected an empty "
                           f"or absent folder. Delete it (or choose another --out) and run again.")
    try:
        manifest = json.loads(manifest_path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as exc:
        raise ReleaseError(f"{manifest_path} is unreadable ({exc}). Delete {final} and run again.") from None
    differs = [k for k, v in identity.items() if manifest.get(k) != v]
    if differs:
        shown = "; ".join(f"{k}: found {manifest.get(k)!r}, asked for {identity[k]!r}" for k in differs)
        raise ReleaseError(f"{final} already holds a different release ({shown}). Delete it or choose another "
                           f"--out to write this one.")
    return True


def _remove_stale_partials(out_dir: Path, version: str) -> None:
    for partial in out_dir.glob(f".hint-{version}.partial-*"):
        try:
            pid = int(partial.name.rsplit("-", 1)[1])
            os.kill(pid, 0)
        except (ValueError, ProcessLookupError):
            shutil.rmtree(partial, ignore_errors=True)
        except PermissionError:
            pass


def build_release(version: str, out_dir: Path, *, episodes_per_class: int | None = None, seed: int | None = None,
                  workers: int | None = None, progress: bool = True, recorder: Recorder | None = None,
                  id_key_file: str | Path | None = None) -> Path:
    """Generate release ``version`` into ``out_dir/hint-<version>/`` and return that folder.

    Args:
        version: a version of ``schemas/versions.json`` (``"1.0"``, ``"mini"``).
        out_dir: the parent folder (for example the data root ``$HINT_DATA_HOME``).
        episodes_per_class: override both the training and the test episodes per class.
        seed: override the version's base seed.
        workers: worker processes (default: all cores).
        progress: show progress bars on stderr.
        recorder: the episode source (default: :func:`generator.recorder.record_episodes` with the
            shipped SAC policies); tests pass :func:`generator.release.scripted.scripted_episodes`.
        id_key_file: a file whose bytes key the test ids (a hidden-label release); without it a keyed
            version derives its key from its seed. The key is never written into the release.

    If the folder already holds this exact release (same version, generator, config digest, seeds
    and counts) it is returned untouched; if it holds anything else, :class:`ReleaseError`.
    """
    p = preset(version, episodes_per_class, seed)
    try:
        config = load_world(p.config)  # the preset's world: its config overrides and its policies
    except ConfigError as exc:
        raise ReleaseError(f"version {version!r}: {exc}") from None
    digest = config_digest(config)
    if recorder is None:
        check_shipped_policies(p.config)
    id_key = id_key_for(p, id_key_file)
    identity = _identity(p, digest, recorder, id_rule(p, id_key_file, id_key))
    out_dir = Path(out_dir).expanduser()
    final = out_dir / f"hint-{version}"
    if _check_existing(final, identity):
        if progress:
            print(f"{final} already holds this complete release; nothing to do.", file=sys.stderr)
        return final
    n_workers = workers if workers is not None else (os.cpu_count() or 1)
    if n_workers < 1:
        raise ReleaseError(f"--workers must be at least 1, got {workers}. Leave it out to use all cores.")
    partial = out_dir / f".hint-{version}.partial-{os.getpid()}"
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
        _remove_stale_partials(out_dir, version)
        shutil.rmtree(partial, ignore_errors=True)
        partial.mkdir()
        threads = preload_policies(p.config) if recorder is None else None
        try:
            _write(p, config, digest, identity, partial, n_workers, progress, recorder, id_key)
        finally:
            if threads is not None:
                sys.modules["torch"].set_num_threads(threads)  # leave the caller's torch as it was
        os.rename(partial, final)
    except BaseException as exc:
        shutil.rmtree(partial, ignore_errors=True)
        if isinstance(exc, OSError) and exc.errno in (errno.ENOSPC, errno.EDQUOT):
            raise ReleaseError(f"the disk is full while writing {final} ({exc.strerror}: {exc.filename or out_dir})."
                               f" The partial release was removed. Free space (release 1.0 needs about 1 GB) or "
                               f"choose another --out.") from None
        if isinstance(exc, OSError):
            raise ReleaseError(f"cannot write the release into {out_dir}: {exc}. The partial release was removed. "
                               f"Check the folder's permissions or choose another --out.") from None
        raise
    return final


def _stack(results: list[dict[str, Any]], key: str, level: int | None = None, axis: int = 0) -> np.ndarray:
    """Join one array of every chunk along the episode axis (axis 1 for column-major (C, E, T) arrays)."""
    if level is None:
        return np.concatenate([r[key] for r in results], axis=axis)
    return np.concatenate([r["obs"][level][key] for r in results], axis=axis)


def _write(p: Preset, config: dict[str, Any], digest: str, identity: dict[str, Any], root: Path, workers: int,
           progress: bool, recorder: Recorder | None, id_key: bytes | None) -> None:
    from tqdm import tqdm

    test_chunks = make_chunks(p.version, p.seed, "test", p.test_per_class, NOISE_LEVELS, id_key)
    train_chunks = make_chunks(p.version, p.seed, "train", p.train_per_class, (0.0,))
    # The heavier test chunks (three noise levels) go first: the parent writes the test set while the
    # workers simulate the training episodes, and the last chunks to finish are the short ones.
    chunks = test_chunks + train_chunks
    log = FileLog(root)
    meta = {"hint.dataset_version": p.version, "hint.format_version": LAYOUT["format_version"],
            "hint.config_digest": digest, "hint.generator_version": generator.__version__}
    results: list[dict[str, Any] | None] = [None] * len(chunks)
    n_test = len(test_chunks)
    test_card: dict[str, Any] | None = None
    with tqdm(total=3 * (p.train_per_class + p.test_per_class), desc=f"hint-{p.version}: episodes", unit="ep",
              disable=not progress, file=sys.stderr) as bar:
        for i, result in run_chunks(chunks, recorder, config, workers, p.config):
            results[i] = result
            bar.update(len(chunks[i].ks))
            if test_card is None and all(r is not None for r in results[:n_test]):
                bar.set_postfix_str("writing the test set")
                test_card = _write_test(p, [r for r in results[:n_test] if r is not None], log, meta)
                bar.set_postfix_str("")
    train = [r for r in results[n_test:] if r is not None]
    assert test_card is not None and len(train) == len(train_chunks)
    train_card = _write_train(p, train, log, meta)
    card_inputs = {"preset": p, "config": config, "digest": digest, "rate_hz": test_card["rate_hz"],
                   "behaviour": identity["behaviour"],
                   "train": train_card, "test": test_card, "triggers": test_card["triggers"]}
    card, summary = render_datacard(card_inputs)
    log.write_bytes(FILES["datacard"], card.encode("utf-8"))

    n_snapshots = len(test_card["triggers"])
    manifest = dict(identity)
    manifest.update({
        "public": False,
        "description": p.description,
        "counts": {"snapshots": n_snapshots, "snapshot_files": n_snapshots * len(NOISE_LEVELS),
                   "rows": {e["path"]: e["rows"] for e in log.manifest_files() if e["rows"] is not None},
                   **summary},
        "files": log.manifest_files(),
    })
    text = json.dumps(manifest, indent=2, sort_keys=True) + "\n"
    write_bytes_atomically(root / FILES["manifest"], text)


def _labels_and_ks(results: list[dict[str, Any]]) -> tuple[np.ndarray, list[int]]:
    labels = np.concatenate([np.array(r["chunk"].labels, np.int8) for r in results])
    return labels, [k for r in results for k in r["chunk"].ks]


def _write_train(p: Preset, train: list[dict[str, Any]], log: FileLog, meta: dict[str, str]) -> dict[str, Any]:
    """The training corpus, split 60/20/20 by episode within each class; returns the data card's inputs."""
    rate = int(train[0]["rate_hz"])
    labels, ks = _labels_and_ks(train)
    ids = [eid for r in train for eid in r["chunk"].episode_ids]
    splits = [split_of(k, p.train_per_class) for k in ks]
    lidar, valid = _stack(train, "lidar", 0, axis=1), _stack(train, "valid", 0)
    log.write_table(FILES["train_lidar"], tables.lidar_table(
        ids, lidar, valid, rate, splits, labels, _stack(train, "actions", axis=1)), meta)
    skeleton = _stack(train, "skeleton", 0, axis=1)
    log.write_table(FILES["train_skeleton"], tables.skeleton_table(ids, skeleton, rate, splits, labels), meta)
    return {"labels": labels, "splits": splits, "human_xy": _stack(train, "human_xy"),
            "speed": _stack(train, "human_speed"), "d_hr": _stack(train, "d_hr"), "lidar": lidar, "valid": valid,
            "skeleton": skeleton}


def _write_test(p: Preset, test: list[dict[str, Any]], log: FileLog, meta: dict[str, str]) -> dict[str, Any]:
    """The test set (opaque ids, rows sorted by id), triggers and snapshots; returns the data card's inputs."""
    rate = int(test[0]["rate_hz"])
    robot_pose = test[0]["robot_pose"]
    labels, _ = _labels_and_ks(test)
    ids = [eid for r in test for eid in r["chunk"].episode_ids]
    if len(set(ids)) != len(ids):
        raise ReleaseError("two test episodes got the same opaque id; choose another --seed.")
    order = np.argsort(np.array(ids))
    test_ids = [ids[i] for i in order]
    labels = labels[order]
    human_xy, human_yaw = _stack(test, "human_xy")[order], _stack(test, "human_yaw")[order]
    d_hr, phase = _stack(test, "d_hr")[order], _stack(test, "phase")[order]
    log.write_table(FILES["test_labels"], tables.labels_table(test_ids, labels), meta)
    log.write_table(FILES["test_truth"], tables.truth_table(test_ids, robot_pose, human_xy, human_yaw, d_hr, phase,
                                                           rate), meta)
    triggers = find_triggers(test_ids, labels, d_hr, rate)
    log.write_table(FILES["test_triggers"], trigger_table(triggers, rate), meta)
    levels = {}
    for level, sigma in enumerate(NOISE_LEVELS):
        lidar, valid = _stack(test, "lidar", level, axis=1)[:, order], _stack(test, "valid", level)[order]
        skeleton = _stack(test, "skeleton", level, axis=1)[:, order]
        log.write_table(FILES["test_lidar"].format(noise=sigma), tables.lidar_table(test_ids, lidar, valid, rate), meta)
        log.write_table(FILES["test_skeleton"].format(noise=sigma), tables.skeleton_table(test_ids, skeleton, rate),
                        meta)
        levels[sigma] = {"lidar": lidar, "valid": valid, "skeleton": skeleton}
    # the snapshot files were cut in the workers; here they are only written
    for r in test:
        for path, data, sha in r["snapshots"]:
            log.write_bytes(path, data, sha256=sha)
        r["snapshots"] = []
    if sum(1 for f in log.entries if f.endswith(".pkl")) != len(triggers) * len(NOISE_LEVELS):
        raise ReleaseError("the snapshot files do not match the trigger table; this is a bug, please report it.")
    return {"labels": labels, "human_xy": human_xy, "speed": _stack(test, "human_speed")[order], "d_hr": d_hr,
            "levels": levels, "triggers": triggers, "rate_hz": rate}
