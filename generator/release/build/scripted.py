"""A scripted kinematic stand-in for the behaviour recorder (no physics, no learned policies).

Same signature and output as :func:`generator.recorder.record_episodes`. It exists so that the
sensors and the release writer can be tested and timed on their own; shipped releases always
use the recorder with the trained SAC policies. Collaborative people walk to the approach point
in front of the robot and stay there facing it; adversarial ones walk to the drop-offs by way of
a point beside the robot's keep-out disc; neutral ones visit random waypoints.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from generator.config import load_config
from generator.episodes import PHASES, EpisodeBatch


def scripted_episodes(labels: np.ndarray, seeds: np.ndarray, config: dict[str, Any] | None = None,
                      policies: Any = None, deterministic: bool = False, progress: bool = False) -> EpisodeBatch:
    """Simulate ``len(labels)`` episodes of simple unicycle motion, all in lockstep."""
    cfg = config or load_config()
    labels = np.asarray(labels, np.int8)
    seeds = np.asarray(seeds, np.int64)
    e = labels.size
    rate = int(cfg["rates"]["control_hz"])
    t_n = round(cfg["episode"]["duration_s"] * rate)
    dt = 1.0 / rate
    robot = np.array([cfg["robot"]["x"], cfg["robot"]["y"], cfg["robot"]["yaw"]])
    rngs = [np.random.default_rng([int(s), 99]) for s in seeds]
    sp = cfg["spawn"]
    pos = np.array([[r.uniform(sp["x_min"], sp["x_max"]), r.uniform(sp["y_min"], sp["y_max"])] for r in rngs])
    yaw = np.array([r.uniform(-np.pi, np.pi) for r in rngs])
    v = np.zeros(e)
    w = np.zeros(e)
    approach = robot[:2] + cfg["behaviours"]["collaborative"]["approach_offset"] * np.array(
        [np.cos(robot[2]), np.sin(robot[2])])
    drop = np.array(cfg["behaviours"]["adversarial"]["dropoffs"], float)
    which = np.array([int(r.integers(2)) for r in rngs])
    via = np.ones(e, bool)
    margin = cfg["behaviours"]["neutral"]["waypoint_margin"]
    width, length = cfg["world"]["lab_width"], cfg["world"]["lab_length"]

    def waypoint(k: int) -> np.ndarray:
        return np.array([rngs[k].uniform(margin, width - margin), rngs[k].uniform(margin + 2.5, length - margin)])

    target = np.where((labels == 1)[:, None], approach, 0.0)
    for k in np.flatnonzero(labels == 2):
        target[k] = waypoint(k)
    out = {name: np.zeros((e, t_n, *shape)) for name, shape in
           (("xy", (2,)), ("yaw", ()), ("v", ()), ("w", ()), ("act", (2,)), ("target", (2,)))}
    phase = np.zeros((e, t_n), np.int8)
    engaged = np.zeros(e, bool)
    vmax, wmax = cfg["human"]["v_max"], cfg["human"]["omega_max"]
    for i in range(t_n):
        adv = labels == 0
        goal = drop[which]
        side = np.where(goal[:, 0] < robot[0], -1.6, 1.6)
        via_pt = np.stack([robot[0] + side, np.full(e, robot[1] + 1.4)], -1)
        target = np.where((adv & via)[:, None], via_pt, np.where(adv[:, None], goal, target))
        out["xy"][:, i], out["yaw"][:, i], out["v"][:, i], out["w"][:, i] = pos, yaw, v, w
        out["target"][:, i] = target
        phase[:, i] = np.select([labels == 0, engaged, labels == 1], [PHASES.index("deliver"),
                                PHASES.index("engaged"), PHASES.index("approach")], PHASES.index("explore"))
        d = target - pos
        dist = np.linalg.norm(d, axis=1)
        err = (np.arctan2(d[:, 1], d[:, 0]) - yaw + np.pi) % (2 * np.pi) - np.pi
        face_robot = (np.arctan2(robot[1] - pos[:, 1], robot[0] - pos[:, 0]) - yaw + np.pi) % (2 * np.pi) - np.pi
        err = np.where(engaged, face_robot, err)
        w_cmd = np.clip(2.0 * err, -wmax, wmax)
        v_cmd = np.where(engaged, 0.0, vmax * np.clip(np.cos(err), 0.0, 1.0) * np.clip(dist / 0.8, 0.2, 1.0))
        out["act"][:, i] = np.stack([2 * v_cmd / vmax - 1, w_cmd / wmax], -1)
        v = v + np.clip(v_cmd - v, -cfg["human"]["accel_max"] * dt, cfg["human"]["accel_max"] * dt)
        w = w + np.clip(w_cmd - w, -cfg["human"]["alpha_max"] * dt, cfg["human"]["alpha_max"] * dt)
        yaw = (yaw + w * dt + np.pi) % (2 * np.pi) - np.pi
        pos = pos + (v * dt)[:, None] * np.stack([np.cos(yaw), np.sin(yaw)], -1)
        arrived = dist < 0.4
        engaged |= (labels == 1) & arrived
        passed = adv & via & arrived
        via &= ~passed
        delivered = adv & ~via & arrived
        which = np.where(delivered, 1 - which, which)
        via |= delivered
        for k in np.flatnonzero((labels == 2) & arrived):
            target[k] = waypoint(k)
    return EpisodeBatch(labels=labels, seeds=seeds, human_xy=out["xy"], human_yaw=out["yaw"],
                        human_speed=out["v"], human_omega=out["w"], actions=out["act"].astype(np.float32),
                        target_xy=out["target"], phase=phase, robot_pose=robot, rate_hz=rate)
