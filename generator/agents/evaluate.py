"""Behaviour bars of the agents: seeded 60 s episodes per intent, sampled like data generation.

Definitions (issue 2 / docs/design.md section 3): *reach* = the collaborator came within its arrival
radius of the approach point within 30 s; *delivery* = at least one adversarial drop-off
completed without breaking the clearance on that leg; *clearance* = the adversary was never
closer than ``behaviours.adversarial.clearance`` (1.0 m, centre to centre) to the robot in the
whole episode; *waypoint3* = the neutral walker visited at least 3 waypoints; *out_of_bounds* =
episodes whose person left the lab. Episode ``k`` of an evaluation with seed ``S`` is seeded
``EVAL_SEED_BASE + 1000 * S + k`` (the same seeds for every intent).

Every intent also gets the world statistics of docs/design.md section 11 (:mod:`generator.world_stats`),
from the sensors run on the same episodes at sigma 0: ``wall_contact`` (share of frames within
0.35 m of a wall), ``detected_in_camera_range`` (share of frames inside the camera's depth range
with a person in the skeleton stream), ``valid_track`` (share of frames with a valid laser track)
and the walking speed (``speed_mean``, ``speed_p90``, m/s, over frames faster than 0.2 m/s).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from generator.config import load_config
from generator.episodes import INTENTS
from generator.errors import GeneratorError
from generator.world_stats import WORLD_BARS
from schemas.kit.params import Interval, Param

EVAL_SEED_BASE = 900_000_000
REACH_WITHIN_S = 30.0
BARS = {("collaborative", "reach_rate"): 0.95, ("adversarial", "delivery_rate"): 0.90,
        ("adversarial", "clearance_rate"): 0.95, ("neutral", "waypoint3_rate"): 0.90}
EPISODES = Param("episodes", Interval(int, 1), caller="evaluate_agents",
                 fix="Pass --episodes 1 or more (50 by default).")


def eval_seeds(episodes: int, seed: int) -> np.ndarray:
    """The episode seeds of an evaluation run."""
    return EVAL_SEED_BASE + 1000 * int(seed) + np.arange(int(episodes), dtype=np.int64)


def evaluate_agents(episodes: int = 50, seed: int = 0, config: dict[str, Any] | None = None,
                    policies: dict[str, Any] | None = None, intents: tuple[str, ...] = INTENTS,
                    deterministic: bool = False, progress: bool = False) -> dict[str, dict[str, Any]]:
    """Run ``episodes`` seeded episodes per intent (one lockstep batch) and return the bar statistics."""
    from generator.recorder import simulate

    config = config if config is not None else load_config()
    episodes = EPISODES.check(episodes, GeneratorError)
    seeds_one = eval_seeds(episodes, seed)
    labels = np.repeat([INTENTS.index(name) for name in intents], episodes)
    seeds = np.tile(seeds_one, len(intents))
    batch, stats = simulate(labels, seeds, config=config, policies=policies, deterministic=deterministic,
                            progress=progress)
    world = _world_statistics(batch, config)
    clearance = config["behaviours"]["adversarial"]["clearance"]
    out: dict[str, dict[str, Any]] = {}
    for name in intents:
        m = labels == INTENTS.index(name)
        n = int(m.sum())
        oob = int(stats["out_of_bounds"][m].sum())
        if name == "collaborative":
            first = stats["first_goal_t"][m]
            reached = np.isfinite(first) & (first <= REACH_WITHIN_S)
            out[name] = {"episodes": n, "reach_rate": float(reached.mean()),
                         "median_reach_s": round(float(np.median(first[reached])), 2) if reached.any() else None,
                         "out_of_bounds": oob}
        elif name == "adversarial":
            out[name] = {"episodes": n, "delivery_rate": float((stats["deliveries"][m] >= 1).mean()),
                         "clearance_rate": float((stats["min_robot_distance"][m] >= clearance).mean()),
                         "min_distance_m": round(float(stats["min_robot_distance"][m].min()), 3),
                         "out_of_bounds": oob}
        else:
            out[name] = {"episodes": n, "waypoint3_rate": float((stats["goals"][m] >= 3).mean()),
                         "out_of_bounds": oob}
        out[name].update(world(m))
    return out


def _world_statistics(batch: Any, config: dict[str, Any]) -> Any:
    """A function of an episode mask giving the section 11 shares and speeds of those episodes."""
    from generator.sensors.pipeline import observe
    from generator.world_stats import class_shares, person_in_frame, wall_distance

    seen = observe(batch, config, (0.0,))[0]
    person = person_in_frame(seen.skeleton)
    d_hr = batch.distance_to_robot()
    walls = wall_distance(batch.human_xy, config)

    def stats(m: np.ndarray) -> dict[str, Any]:
        shares = class_shares(walls[m], d_hr[m], person[m], seen.track_valid[m], config)
        moving = batch.human_speed[m][batch.human_speed[m] > 0.2]
        return {**{k: round(v, 3) for k, v in shares.items()},
                "speed_mean": round(float(moving.mean()), 2) if moving.size else None,
                "speed_p90": round(float(np.quantile(moving, 0.9)), 2) if moving.size else None}

    return stats


def world_bar_failures(result: dict[str, dict[str, Any]]) -> list[str]:
    """The section 11 world bars ``result`` misses: wall contact at most 3 % per class, and the spread
    between classes of the detected-in-camera-range share at most 15 points, of the valid-track share
    at most 10 (release 1.0 misses them; 2.0 is built to meet them)."""
    misses = [f"{intent} wall_contact = {values['wall_contact']:.3f} > {WORLD_BARS['wall_contact']}"
              for intent, values in result.items() if values["wall_contact"] > WORLD_BARS["wall_contact"]]
    for key in ("detected_in_camera_range", "valid_track"):
        shares = {intent: values[key] for intent, values in result.items()}
        spread = max(shares.values()) - min(shares.values())
        if len(shares) > 1 and spread > WORLD_BARS[key]:
            shown = ", ".join(f"{k} {v:.2f}" for k, v in shares.items())
            misses.append(f"{key} differs by {spread:.2f} > {WORLD_BARS[key]:.2f} between classes ({shown})")
    return misses


def bar_failures(result: dict[str, dict[str, Any]]) -> list[str]:
    """The behaviour bars ``result`` misses, as readable lines (empty when all are met)."""
    misses = []
    for (intent, key), bar in BARS.items():
        if intent in result and result[intent][key] < bar:
            misses.append(f"{intent} {key} = {result[intent][key]:.2f} < {bar:.2f}")
    for intent, values in result.items():
        if values["out_of_bounds"]:
            misses.append(f"{intent}: {values['out_of_bounds']} episode(s) left the lab")
    return misses
