"""The data card's "World and sensors per class" section (docs/design.md section 11), for named worlds.

Per class, over the training corpus and the test set at sigma 0: the share of frames within
0.35 m of a wall, the share of frames with a person in the skeleton stream among those inside the
camera's depth range, the share of frames with a valid laser track, and the walking-speed
distribution. The section 11 bars (wall contact at most 3 % per class; spreads between classes
of at most 15 points for the camera and 10 for the track) are checked and the result printed.
Release 1.0 (the ``default`` world) does not get this section: its card's "Known flaws" section
(:mod:`generator.release.card.flaws`) gives the same shares against these bars.
"""

from __future__ import annotations

from typing import Any

import numpy as np

import schemas
from generator.world_stats import WALL_CONTACT_M, WORLD_BARS, class_shares

LABELS: tuple[str, ...] = tuple(schemas.layout()["labels"])


def _table(header: list[str], rows: list[list[Any]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)


def world_shares(inputs: dict[str, Any]) -> dict[str, dict[str, float]]:
    """Per class: the section 11 shares and walking-speed quantiles (training corpus + test set at sigma 0)."""
    train, test, config = inputs["train"], inputs["test"], inputs["config"]
    level = test["levels"][min(test["levels"])]
    labels = np.concatenate([train["labels"], test["labels"]])
    walls = np.concatenate([train["wall_distance"], test["wall_distance"]])
    d_hr = np.concatenate([train["d_hr"], test["d_hr"]])
    valid = np.concatenate([train["valid"], level["valid"]])
    person = np.concatenate([train["person"], level["person"]])
    speed = np.concatenate([train["speed"], test["speed"]]).astype(np.float64)
    out = {}
    for lab, name in enumerate(LABELS):
        m = labels == lab
        if not m.any():
            continue
        row = class_shares(walls[m], d_hr[m], person[m], valid[m], config)
        moving = speed[m][speed[m] > 0.2]
        quantiles = np.quantile(moving, [0.1, 0.5, 0.9]) if moving.size else [np.nan] * 3
        row.update(moving_share=float((speed[m] > 0.2).mean()), speed_mean=float(moving.mean()) if moving.size
                   else float("nan"), speed_p10=float(quantiles[0]), speed_p50=float(quantiles[1]),
                   speed_p90=float(quantiles[2]))
        out[name] = row
    return out


def world_bar_misses(shares: dict[str, dict[str, float]]) -> list[str]:
    """The section 11 bars that ``shares`` misses, as readable lines."""
    misses = [f"{name}: {100 * s['wall_contact']:.1f} % of frames within {WALL_CONTACT_M} m of a wall (> 3 %)"
              for name, s in shares.items() if s["wall_contact"] > WORLD_BARS["wall_contact"]]
    for key, what in (("detected_in_camera_range", "detected-in-camera-range"), ("valid_track", "valid-track")):
        values = [s[key] for s in shares.values() if np.isfinite(s[key])]
        if len(values) > 1 and max(values) - min(values) > WORLD_BARS[key]:
            misses.append(f"{what} shares differ by {100 * (max(values) - min(values)):.1f} points between classes "
                          f"(at most {100 * WORLD_BARS[key]:.0f})")
    return misses


def render_world_section(inputs: dict[str, Any]) -> tuple[str, dict[str, Any]]:
    """The section's Markdown and its figures for the manifest's ``counts``."""
    shares = world_shares(inputs)
    rows = [[name, f"{100 * s['wall_contact']:.1f} %", f"{100 * s['detected_in_camera_range']:.1f} %",
             f"{100 * s['valid_track']:.1f} %", f"{100 * s['moving_share']:.0f} %",
             f"{s['speed_p10']:.2f} / {s['speed_p50']:.2f} / {s['speed_p90']:.2f}", f"{s['speed_mean']:.2f}"]
            for name, s in shares.items()]
    cam = inputs["config"]["sensors"]["camera"]
    misses = world_bar_misses(shares)
    text = "\n".join([
        "\n\n## World and sensors per class (docs/design.md section 11)\n",
        f"Training corpus and test set at sigma 0. *Wall contact*: body centre within {WALL_CONTACT_M} m of a wall. "
        f"*Detected in camera range*: among the frames whose distance to the robot is within the camera's "
        f"{cam['depth_min']:g}-{cam['depth_max']:g} m depth range, the share with a person in the skeleton stream. "
        "*Valid track*: share of all frames with `track_valid`. Speeds are over frames faster than 0.2 m/s.\n",
        _table(["class", "wall contact", "detected in camera range", "valid track", "moving",
                "speed p10 / p50 / p90 m/s", "mean moving speed"], rows),
        "\nSection 11 bars (wall contact <= 3 % per class; detected-in-camera-range shares within 15 points, "
        "valid-track shares within 10 points between classes): "
        + ("all met." if not misses else "MISSED: " + "; ".join(misses) + "."),
    ])
    summary: dict[str, Any] = {"world_shares": {name: {k: round(v, 4) for k, v in s.items()}
                                                for name, s in shares.items()}}
    if inputs["config"]["behaviours"]["controller"] == "shared":
        commit_text, summary["commit_s"] = render_commitment(inputs)
        text += commit_text
    return text, summary


def render_commitment(inputs: dict[str, Any]) -> tuple[str, dict[str, list[float]]]:
    """The 3.0 world's paragraph: one controller, the commitment times per class, the layout and gaze draws."""
    config, train, test = inputs["config"], inputs["train"], inputs["test"]
    beh, robot = config["behaviours"], config["robot"]
    commit, adv, col = beh["commit"], beh["adversarial"], beh["collaborative"]
    rate = inputs["rate_hz"]
    labels = np.concatenate([train["labels"], test["labels"]])
    frames = np.concatenate([train["commit_frame"], test["commit_frame"]]) if train.get("commit_frame") is not None \
        else np.full(len(labels), -1)
    quantiles, rows = {}, []
    for lab, name in enumerate(LABELS):
        seconds = frames[(labels == lab) & (frames >= 0)] / rate
        if not seconds.size:
            continue
        q = np.quantile(seconds, [0.1, 0.5, 0.9])
        quantiles[name] = [round(float(v), 2) for v in q]
        rows.append([name, int(seconds.size), f"{q[0]:.1f} / {q[1]:.1f} / {q[2]:.1f}",
                     f"{beh[name]['glance_rate_mean']:g}/s"])
    text = "\n".join([
        "\n\n### One controller, a commitment time, a layout per episode (docs/design.md section 13)\n",
        "One goal-conditioned SAC policy walks every class; it never sees the class. Each episode draws its "
        f"commitment time from one lognormal for every class (median {commit['time_median_s']:g} s, log std "
        f"{commit['time_sigma']:g}, clipped to {commit['time_min_s']:g}-{commit['time_max_s']:g} s): before it "
        "the person walks via points of the shared route with the adversary's keep-out disc (phase `route`), from "
        "it toward the class goal. Before commitment every class's motion comes from the same draws and the same "
        "controller; the commitment frame is in the private `test/truth.parquet` (`commit_frame`). Each person "
        f"also draws a rate of glances at the robot, Gamma with shape {beh['gaze']['shape']:g} and the class "
        "mean below. The layout is drawn per episode: the robot moves by up to "
        f"+-{robot['x_jitter']:g} m / +-{robot['y_jitter']:g} m and turns by up to +-{robot['yaw_jitter']:g} rad; "
        f"its drop-off tables move with it, plus up to +-{adv['dropoff_jitter_x']:g} m / "
        f"+-{adv['dropoff_jitter_y']:g} m each; the approach point lies "
        f"{col['approach_offset']:g} +- {col['approach_jitter_along']:g} m ahead of it and up to "
        f"{col['approach_jitter_lateral']:g} m to either side.\n",
        _table(["class", "episodes", "commitment s p10 / p50 / p90", "glance rate mean"], rows),
    ])
    return text, quantiles
