"""The inputs of the shortcut audit's probes: snapshot windows and what each probe may see of them.

Every probe sees the 30-frame window that ends at a snapshot's trigger frame (the snapshot a
model gets), or only the trigger table. A probe's features are deliberately narrow, so a high
accuracy names the shortcut: ``presence`` (is a person detected, is the track valid),
``position`` (where the person is at the trigger frame), ``speed`` (how fast they move),
``metadata`` (only the snapshot's own trigger and when it fired), ``trigger_table`` (the
episode's whole trigger table, future triggers included: what 1.0's labels leaked through; the
public export withholds it, so it is reported but not gated) and the ``summary`` probe (summaries
of everything in the window; 2.0 called it the "ceiling", but it is no bound). The modality probes
say where the information is: ``lidar`` (summaries of the tracked state), ``skeleton`` (summaries
of the head cues and the body the camera sees, :mod:`generator.release.audit.head_cues`) and
``both``. Missing values are NaN, which the gradient-boosted probes handle natively.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

import schemas
from generator.release.audit import head_cues
from generator.sensors.skeleton import VISIBLE

LAYOUT = schemas.layout()
WINDOW: int = int(LAYOUT["window"])
SPATIAL: tuple[int, ...] = tuple(int(r) for r in LAYOUT["triggers"]["spatial"])
TEMPORAL: tuple[int, ...] = tuple(int(t) for t in LAYOUT["triggers"]["temporal"])
RATE_HZ: int = int(LAYOUT["rate_hz"])
X_R, Y_R, X_H, Y_H, YAW_H, VX, VY, WZ = 0, 1, 3, 4, 5, 6, 7, 8


@dataclass(frozen=True)
class AuditEpisodes:
    """Episodes as dense arrays: ``lidar`` (E, T, 9), ``track_valid`` (E, T), ``skeleton`` (E, T, 135),
    ``present`` (E, T) frames that exist, ``label`` (E,)."""

    lidar: np.ndarray
    track_valid: np.ndarray
    skeleton: np.ndarray
    present: np.ndarray
    label: np.ndarray


@dataclass(frozen=True)
class Snapshots:
    """Snapshot positions: ``episode`` (N,) row in the episodes, ``trigger_type`` (N,) 'spatial' or
    'temporal', ``trigger_value`` (N,), ``frame`` (N,)."""

    episode: np.ndarray
    trigger_type: np.ndarray
    trigger_value: np.ndarray
    frame: np.ndarray

    def __len__(self) -> int:
        return int(self.episode.shape[0])

    def cell(self) -> np.ndarray:
        """(N,) cell names: 'spatial-3', 'temporal-5', ..."""
        return np.array([f"{t}-{v}" for t, v in zip(self.trigger_type, self.trigger_value, strict=True)])


def tracked_snapshots(episodes: AuditEpisodes, spatial: tuple[int, ...] = SPATIAL) -> Snapshots:
    """The trigger rules of docs/design.md section 5 applied to the episodes' own tracked state.

    The training tables carry no ground-truth distance, so a spatial trigger at ``r`` is the
    first frame with a valid track whose tracked distance to the (odometry) robot is <= ``r``;
    a temporal trigger at ``tau`` is frame ``rate * tau``. ``hint-data audit --split val`` and
    the release build's gate cut the validation snapshots with this same rule. ``spatial``: the
    release's spatial trigger distances (3.0 has no 1 m trigger).
    """
    lid = episodes.lidar
    dist = np.hypot(lid[..., X_H] - lid[..., X_R], lid[..., Y_H] - lid[..., Y_R])
    seen = episodes.track_valid & episodes.present
    rows: list[tuple[int, str, int, int]] = []
    for e in range(lid.shape[0]):
        for r in spatial:
            hit = np.flatnonzero(seen[e] & (dist[e] <= r))
            if hit.size:
                rows.append((e, "spatial", r, int(hit[0])))
        for tau in TEMPORAL:
            frame = RATE_HZ * tau
            if frame < lid.shape[1] and episodes.present[e, frame]:
                rows.append((e, "temporal", tau, frame))
    return snapshots_from_rows(rows)


def snapshots_from_rows(rows: list[tuple[int, str, int, int]]) -> Snapshots:
    """:class:`Snapshots` from ``(episode, trigger_type, trigger_value, frame)`` rows."""
    return Snapshots(episode=np.array([r[0] for r in rows], np.int64),
                     trigger_type=np.array([r[1] for r in rows], dtype=object),
                     trigger_value=np.array([r[2] for r in rows], np.int64),
                     frame=np.array([r[3] for r in rows], np.int64))


@dataclass(frozen=True)
class Windows:
    """The snapshot windows: ``lidar`` (N, W, 9), ``skeleton`` (N, W, 135), ``valid`` (N, W) frames that
    exist, ``track`` (N, W) valid track, ``person`` (N, W) person detected by the camera."""

    lidar: np.ndarray
    skeleton: np.ndarray
    valid: np.ndarray
    track: np.ndarray
    person: np.ndarray


def cut_windows(episodes: AuditEpisodes, snaps: Snapshots) -> Windows:
    """The W-frame windows ending at each snapshot's frame, front-padded (valid False) like the snapshot files."""
    idx = snaps.frame[:, None] + np.arange(-WINDOW + 1, 1)[None, :]
    inside = idx >= 0
    idx = np.clip(idx, 0, None)
    e = snaps.episode[:, None]
    valid = inside & episodes.present[e, idx]
    lidar = np.where(valid[..., None], episodes.lidar[e, idx], 0.0).astype(np.float32)
    skeleton = np.where(valid[..., None], episodes.skeleton[e, idx], 0.0).astype(np.float32)
    track = valid & episodes.track_valid[e, idx]
    person = valid & (skeleton[..., 3:132:4].max(axis=-1) > 0)
    return Windows(lidar, skeleton, valid, track, person)


def _masked(values: np.ndarray, mask: np.ndarray, how: str) -> np.ndarray:
    """Mean / std / min / max of ``values`` (N, W[, F]) over the frames in ``mask`` (N, W); NaN where none."""
    m = mask if values.ndim == 2 else mask[..., None]
    x = np.where(m, values, np.nan)
    with warnings.catch_warnings():  # an all-NaN window is meant to give NaN
        warnings.simplefilter("ignore", RuntimeWarning)
        return {"mean": np.nanmean, "std": np.nanstd, "min": np.nanmin, "max": np.nanmax}[how](x, axis=1)


def _last(values: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """The value at the trigger frame (the window's last), NaN where ``mask`` is False there."""
    last = values[:, -1].astype(np.float64)
    m = mask[:, -1] if last.ndim == 1 else mask[:, -1, None]
    return np.where(m, last, np.nan)


def presence_features(w: Windows) -> np.ndarray:
    """Person detected / track valid: shares over the window and its last 10 frames, and at the trigger frame."""
    n = np.maximum(w.valid.sum(axis=1), 1)
    tail = w.valid[:, -10:]
    n_tail = np.maximum(tail.sum(axis=1), 1)
    return np.column_stack([w.person.sum(1) / n, w.track.sum(1) / n, w.person[:, -10:].sum(1) / n_tail,
                            w.track[:, -10:].sum(1) / n_tail, w.person[:, -1], w.track[:, -1]]).astype(np.float64)


def _skeleton_centre(w: Windows) -> tuple[np.ndarray, np.ndarray]:
    """(N, W) mean camera-frame x (lateral) and z (depth) of the visible landmarks; NaN without a person."""
    vis = w.skeleton[..., 3:132:4] > VISIBLE
    count = vis.sum(axis=-1)
    with np.errstate(all="ignore"):
        x = np.where(vis, w.skeleton[..., 0:132:4], 0.0).sum(-1) / count
        z = np.where(vis, w.skeleton[..., 2:132:4], 0.0).sum(-1) / count
    return np.where(count > 0, x, np.nan), np.where(count > 0, z, np.nan)


def position_features(w: Windows) -> np.ndarray:
    """Where the person is at the trigger frame: tracked (x, y) and the skeleton's lateral offset and depth."""
    sx, sz = _skeleton_centre(w)
    return np.column_stack([_last(w.lidar[..., X_H], w.track), _last(w.lidar[..., Y_H], w.track),
                            sx[:, -1], sz[:, -1]])


def _speed(w: Windows) -> np.ndarray:
    return np.hypot(w.lidar[..., VX], w.lidar[..., VY]).astype(np.float64)


def speed_features(w: Windows) -> np.ndarray:
    """Tracked walking speed over the window (mean, std, min, max, at the trigger) and mean turn rate."""
    speed = _speed(w)
    turn = np.abs(w.lidar[..., WZ]).astype(np.float64)
    return np.column_stack([_masked(speed, w.track, "mean"), _masked(speed, w.track, "std"),
                            _masked(speed, w.track, "min"), _masked(speed, w.track, "max"), _last(speed, w.track),
                            _masked(turn, w.track, "mean")])


def metadata_features(snaps: Snapshots) -> np.ndarray:
    """Only the snapshot's own trigger: its type, value and frame (when a spatial trigger fires)."""
    return np.column_stack([(snaps.trigger_type == "temporal").astype(np.float64),
                            snaps.trigger_value.astype(np.float64), snaps.frame.astype(np.float64)])


def trigger_table_features(snaps: Snapshots) -> np.ndarray:
    """The whole trigger table of the snapshot's episode: every spatial trigger frame, the future ones too."""
    n_eps = int(snaps.episode.max()) + 1 if len(snaps) else 0
    spatial_frames = np.full((n_eps, len(SPATIAL)), np.nan)
    for e, kind, value, frame in zip(snaps.episode, snaps.trigger_type, snaps.trigger_value, snaps.frame, strict=True):
        if kind == "spatial":
            spatial_frames[e, SPATIAL.index(int(value))] = frame
    if not len(snaps):
        return np.zeros((0, 3 + len(SPATIAL)))
    return np.column_stack([metadata_features(snaps), spatial_frames[snaps.episode]])


def _landmark(w: Windows, i: int, axis: int) -> np.ndarray:
    """(N, W) coordinate ``axis`` (0 x, 1 y, 2 z) of MediaPipe landmark ``i``; NaN where it is not visible."""
    return np.where(w.skeleton[..., 4 * i + 3] > VISIBLE, w.skeleton[..., 4 * i + axis], np.nan).astype(np.float64)


def skeleton_series(w: Windows) -> np.ndarray:
    """(N, W, 11) per-frame skeleton summaries: centre x/y/z, visible share, head offset and turn, body
    turn and width, hands raised, torso height (the cues a camera model reads, without 132 raw columns)."""
    sx, sz = _skeleton_centre(w)
    vis = w.skeleton[..., 3:132:4] > VISIBLE
    count = vis.sum(axis=-1)
    with np.errstate(all="ignore"):
        sy = np.where(count > 0, np.where(vis, w.skeleton[..., 1:132:4], 0.0).sum(-1) / count, np.nan)
        mid = {a: (_landmark(w, 11, a) + _landmark(w, 12, a)) / 2 for a in (0, 1, 2)}
        wrists = (_landmark(w, 15, 1) + _landmark(w, 16, 1)) / 2
        hips = (_landmark(w, 23, 1) + _landmark(w, 24, 1)) / 2
        return np.stack([sx, sy, sz, count / 33.0, _landmark(w, 0, 0) - mid[0], _landmark(w, 0, 2) - mid[2],
                         _landmark(w, 7, 2) - _landmark(w, 8, 2), _landmark(w, 11, 2) - _landmark(w, 12, 2),
                         _landmark(w, 11, 0) - _landmark(w, 12, 0), mid[1] - wrists, hips - mid[1]], axis=-1)


def _track_series(w: Windows) -> np.ndarray:
    """(N, W, 9) per-frame tracked state: position, heading (cos, sin), velocity, turn rate, robot distance, speed."""
    lid = w.lidar.astype(np.float64)
    dist = np.hypot(lid[..., X_H] - lid[..., X_R], lid[..., Y_H] - lid[..., Y_R])
    yaw = lid[..., YAW_H]
    return np.stack([lid[..., X_H], lid[..., Y_H], np.cos(yaw), np.sin(yaw), lid[..., VX], lid[..., VY],
                     lid[..., WZ], dist, _speed(w)], axis=-1)


def _track_summaries(w: Windows) -> np.ndarray:
    """Mean, std, value at the trigger and change since the first tracked frame of :func:`_track_series`."""
    series = _track_series(w)
    first_track = np.argmax(w.track, axis=1)
    first = series[np.arange(len(series)), first_track]
    first = np.where(w.track.any(axis=1)[:, None], first, np.nan)
    return np.column_stack([_masked(series, w.track, "mean"), _masked(series, w.track, "std"),
                            _last(series, w.track), _last(series, w.track) - first])


def _skeleton_summaries(w: Windows) -> np.ndarray:
    """Mean, std and value at the trigger of :func:`skeleton_series` over the frames with a person."""
    skel = skeleton_series(w)
    return np.column_stack([_masked(skel, w.person, "mean"), _masked(skel, w.person, "std"), _last(skel, w.person)])


def summary_features(w: Windows) -> np.ndarray:
    """Summaries of the whole window (mean, std, at the trigger, change): tracked motion, robot distance,
    presence and the skeleton's geometry, head and body cues (2.0's "ceiling" probe, unchanged)."""
    return np.column_stack([presence_features(w), _track_summaries(w), _skeleton_summaries(w)])


def _robot_frame(w: Windows) -> np.ndarray:
    """(N, W, 4) the tracked person seen from the odometry robot: forward and lateral offset in the robot's
    frame, the cosine between the walking direction and the way to the robot, and the closing speed."""
    lid = w.lidar.astype(np.float64)
    dx, dy = lid[..., X_H] - lid[..., X_R], lid[..., Y_H] - lid[..., Y_R]
    yaw_r = lid[..., 2]
    forward = np.cos(yaw_r) * dx + np.sin(yaw_r) * dy
    lateral = -np.sin(yaw_r) * dx + np.cos(yaw_r) * dy
    dist = np.maximum(np.hypot(dx, dy), 1e-6)
    closing = -(lid[..., VX] * dx + lid[..., VY] * dy) / dist  # > 0 while walking toward the robot
    speed = _speed(w)
    with np.errstate(all="ignore"):
        toward = np.where(speed > 0.1, closing / speed, np.nan)
    return np.stack([forward, lateral, toward, closing], axis=-1)


def lidar_features(w: Windows) -> np.ndarray:
    """What the laser and its tracker give: the track's shares over the window, its state summaries and the
    person's geometry relative to the robot (mean, at the trigger, least distance)."""
    n = np.maximum(w.valid.sum(axis=1), 1)
    n_tail = np.maximum(w.valid[:, -10:].sum(axis=1), 1)
    shares = np.column_stack([w.track.sum(1) / n, w.track[:, -10:].sum(1) / n_tail, w.track[:, -1]])
    rel = _robot_frame(w)
    dist = _track_series(w)[..., 7]
    return np.column_stack([shares, _track_summaries(w), _masked(rel, w.track, "mean"), _last(rel, w.track),
                            _masked(rel[..., 3], w.track, "min"), _masked(dist, w.track, "min")])


def _head_series(w: Windows) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(N, W) per frame: head to the robot's bearing (rad), head minus torso yaw (rad), looking at the robot,
    face seen (NaN-free bools where the face is not seen: False)."""
    to_robot = np.where(w.person, head_cues.head_to_robot(w.skeleton), np.nan)
    turn = np.where(w.person, head_cues.head_minus_torso(w.skeleton), np.nan)
    seen = np.isfinite(to_robot)
    with np.errstate(invalid="ignore"):
        looking = seen & (np.abs(to_robot) < np.radians(head_cues.LOOKING_DEG))
    return to_robot, turn, looking, seen


def skeleton_features(w: Windows) -> np.ndarray:
    """What the camera gives: presence, the body's geometry (:func:`skeleton_series`) and the head cues of
    docs/design.md section 13: head yaw to the robot's bearing, head minus torso yaw, the share of frames
    looking at the robot and the glances begun in the window."""
    n = np.maximum(w.valid.sum(axis=1), 1)
    n_tail = np.maximum(w.valid[:, -10:].sum(axis=1), 1)
    to_robot, turn, looking, seen = _head_series(w)
    n_seen = seen.sum(axis=1)
    with np.errstate(all="ignore"):
        look_share = np.where(n_seen > 0, looking.sum(1) / n_seen, np.nan)
    onsets = (looking[:, 1:] & ~looking[:, :-1]).sum(axis=1) + looking[:, 0]
    gaze = np.abs(to_robot)
    cues = np.column_stack([
        w.person.sum(1) / n, w.person[:, -10:].sum(1) / n_tail, w.person[:, -1], seen.sum(1) / n,
        look_share, looking.sum(1) / n, looking[:, -10:].sum(1) / n_tail, looking[:, -1], onsets,
        _masked(gaze, seen, "mean"), _masked(gaze, seen, "min"), _last(gaze, seen),
        _masked(np.cos(to_robot), seen, "mean"), _masked(turn, seen, "mean"), _masked(np.abs(turn), seen, "mean"),
        _masked(turn, seen, "std"), _last(turn, seen),
        _masked(head_cues.face_visibility(w.skeleton), w.person, "mean")])
    return np.column_stack([cues, _skeleton_summaries(w)])


def both_features(w: Windows) -> np.ndarray:
    """:func:`lidar_features` and :func:`skeleton_features` side by side."""
    return np.column_stack([lidar_features(w), skeleton_features(w)])


PROBES: dict[str, str] = {
    "presence": "person detected and track valid (shares over the window, at the trigger frame)",
    "position": "tracked x, y and the skeleton's lateral offset and depth at the trigger frame",
    "speed": "tracked speed (mean, std, min, max, at the trigger) and mean turn rate",
    "metadata": "only the snapshot's own trigger: its type, value and frame (when it fired)",
    "trigger_table": "the episode's whole trigger table (every spatial trigger frame, future ones too); "
                     "withheld from public exports, so reported, not gated",
    "summary": "window summaries: tracked motion, robot distance, presence, skeleton geometry, head and body cues "
               "(2.0's 'ceiling'; no bound)",
    "lidar": "LiDAR window summaries: track shares, tracked motion, the person's offset, heading and closing speed "
             "relative to the robot",
    "skeleton": "skeleton window summaries: presence, head yaw to the robot's bearing, head minus torso yaw, share "
                "of frames looking at the robot, glances begun, body geometry",
    "both": "the LiDAR and the skeleton summaries together",
}
"""Every probe on the release's own windows, by name, with what it sees (audit.json's ``features``)."""
LEGACY_PROBES: tuple[str, ...] = ("presence", "position", "speed", "metadata", "trigger_table", "summary")
"""The probes of 2.0's audit: what a build of a pre-3.0 world runs and writes (its card and manifest)."""
SHORTCUTS: tuple[str, ...] = ("presence", "position", "speed", "metadata")
WITHHELD: tuple[str, ...] = ("trigger_table",)  # what only the private bundle holds: reported, never gated
MODALITIES: tuple[str, ...] = ("lidar", "skeleton", "both")


def probe_kind(probe: str) -> str:
    """The probe's kind in audit.json: ``shortcut``, ``withheld``, ``probe`` (the summary probe) or ``modality``."""
    if probe in SHORTCUTS:
        return "shortcut"
    if probe in WITHHELD:
        return "withheld"
    return "modality" if probe in MODALITIES else "probe"


def probe_features(probe: str, w: Windows, snaps: Snapshots) -> np.ndarray:
    """The (N, F) features probe ``probe`` sees."""
    if probe == "metadata":
        return metadata_features(snaps)
    if probe == "trigger_table":
        return trigger_table_features(snaps)
    return {"presence": presence_features, "position": position_features, "speed": speed_features,
            "summary": summary_features, "lidar": lidar_features, "skeleton": skeleton_features,
            "both": both_features}[probe](w)
