"""The three-episode worked example of docs/evaluation.md, computed by the scorer's own metric functions.

:func:`toy_markdown` renders the example's tables; a test checks that docs/evaluation.md holds
exactly this text and that the numbers equal the hand computation written beside it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hint_eval.scoring import metrics as M
from hint_eval.scoring.metrics import accuracy_auc_samples

FRAMES = 120  # 12 s at 10 Hz: long enough for the 10 s commitment horizon
LABEL_NAMES = ("adversarial", "collaborative", "neutral")


@dataclass(frozen=True)
class Toy:
    """Predictions (class and top probability per frame) and snapshots of three episodes."""

    labels: np.ndarray  # (3,) true class of each episode
    pred: np.ndarray  # (3, FRAMES) predicted class
    confidence: np.ndarray  # (3, FRAMES) top probability
    snapshots: list[tuple[int, str, int, int]]  # (episode, trigger_type, trigger_value, frame)


def toy_case() -> Toy:
    """A: adversarial, predicted collaborative until frame 24, then adversarial (confidence 0.6).
    B: collaborative, flickers neutral / collaborative on frames 0-11 (0.55), then collaborative (0.9).
    C: neutral, predicted adversarial throughout (0.7): it locks on the wrong class."""
    pred = np.zeros((3, FRAMES), np.int8)
    conf = np.zeros((3, FRAMES))
    pred[0, :25], pred[0, 25:], conf[0] = 1, 0, 0.6
    pred[1, :12] = np.where(np.arange(12) % 2 == 0, 2, 1)
    pred[1, 12:] = 1
    conf[1, :12], conf[1, 12:] = 0.55, 0.9
    pred[2], conf[2] = 0, 0.7
    snapshots = [(e, "temporal", tau, 10 * tau) for e in range(3) for tau in (1, 3, 5)]
    snapshots += [(0, "spatial", 3, 40), (0, "spatial", 2, 60), (1, "spatial", 3, 20), (1, "spatial", 2, 35),
                  (2, "spatial", 3, 50)]  # C never comes within 2 m: no snapshot there
    return Toy(np.array([0, 1, 2]), pred, conf, snapshots)


def toy_metrics(toy: Toy | None = None) -> dict:
    """Every early-recognition metric of the toy case, per cell and overall (point estimates)."""
    toy = toy or toy_case()
    frames = np.full(3, FRAMES)
    code = np.array([s[0] for s in toy.snapshots])
    ttype = np.array([s[1] for s in toy.snapshots])
    tvalue = np.array([s[2] for s in toy.snapshots])
    start = np.array([s[3] for s in toy.snapshots])
    label = toy.labels[code]
    correct = toy.pred[code, start] == label
    delay, observed = M.time_to_correct(toy.pred == toy.labels[:, None], frames, code, start)
    flips = M.flip_rate(toy.pred, frames, code, start)
    wrong_lock = M.stable_wrong(toy.pred, code, start, label)
    gaps = M.calibration_gaps(toy.confidence[code, start], correct)
    cells = {}
    for t, v in sorted(set(zip(ttype.tolist(), tvalue.tolist(), strict=True))):
        sel = (ttype == t) & (tvalue == v)
        n = int(sel.sum())
        cells[(t, v)] = {
            "n": n, "accuracy": float(correct[sel].mean()), "mtcp": float(delay[sel].mean()),
            "never_correct_rate": float(np.mean(~observed[sel])), "flip_rate": float(flips[sel].mean()),
            "stable_wrong_rate": float(wrong_lock[sel].mean()),
            "ece": float(M.ece_from_sums(gaps[sel].sum(axis=0), np.asarray(float(n)))),
        }
    curves = accuracy_auc_samples(code, ttype, tvalue, correct, 3, np.zeros((0, 3)))
    rules = {tau: _commits(toy, frames, tau) for tau in (None, *M.COMMIT_TAUS)}
    plain = rules[None]
    taus = np.array(M.COMMIT_TAUS)
    costs = M.decision_cost(np.array([1 - r["accuracy"] for r in rules.values()]),
                            np.array([r["delay"] for r in rules.values()]))
    hard = {t: M.hard_correct(code[ttype == t], correct[ttype == t], 3) for t in M.AUC_TYPES}
    hard["episode"] = M.hard_correct(code, correct, 3)
    return {
        "cells": cells,
        "accuracy_auc": {t: curves[t][0] for t in ("spatial", "temporal")},
        "early_recognition_score": (curves["spatial"][0] + curves["temporal"][0]) / 2,
        "commit": plain["episodes"],
        "commit_accuracy": plain["accuracy"], "commit_earliness": plain["earliness"], "commit_hm": plain["hm"],
        "rules": rules,
        "tau_area": {k: float(M.normalized_area(taus, np.array([rules[t][k] for t in M.COMMIT_TAUS])))
                     for k in ("accuracy", "earliness", "hm")},
        "avg_cost": dict(zip(M.COST_ALPHAS, costs.tolist(), strict=True)),
        "avg_cost_area": float(M.cost_area(costs)),
        "hard_accuracy": {t: float(ok[has].mean()) for t, (has, ok) in hard.items()},
    }


def _commits(toy: Toy, frames: np.ndarray, tau: float | None) -> dict:
    """Each episode's commit under one rule (the plain one for ``tau`` None) and the rule's figures."""
    frame, cls = M.commitment(toy.pred, frames, confidence=None if tau is None else toy.confidence, tau=tau or 0.0)
    early = M.earliness(frame)
    accuracy, earliness = float(np.mean(cls == toy.labels)), float(early.mean())
    return {"episodes": [{"frame": int(f), "class": LABEL_NAMES[c], "right": bool(c == y), "earliness": float(e)}
                         for f, c, y, e in zip(frame, cls, toy.labels, early, strict=True)],
            "accuracy": accuracy, "earliness": earliness, "hm": float(M.harmonic_mean(accuracy, earliness)),
            "delay": float(M.delay_s(frame).mean())}


def _rule_name(tau: float | None) -> str:
    return "5 equal" if tau is None else f"tau {tau:g}"


def toy_markdown() -> str:
    """The worked example's result tables as Markdown (the block docs/evaluation.md embeds)."""
    m = toy_metrics()
    lines = ["| cell | n | accuracy | mtcp (s) | never_correct_rate | stable_wrong_rate | ece | flip_rate (/s) |",
             "|---|---:|---:|---:|---:|---:|---:|---:|"]
    unit = {"spatial": "m", "temporal": "s"}
    for (t, v), c in m["cells"].items():
        lines.append(f"| {t} {v} {unit[t]} | {c['n']} | {c['accuracy']:.4f} | {c['mtcp']:.2f} | "
                     f"{c['never_correct_rate']:.4f} | {c['stable_wrong_rate']:.4f} | {c['ece']:.4f} | "
                     f"{c['flip_rate']:.4f} |")
    rules = m["rules"]
    lines += ["", "| episode | label | " + " | ".join(f"commit: {_rule_name(t)}" for t in rules) + " |",
              "|---|---|" + "---|" * len(rules)]
    for e, (name, y) in enumerate(zip("ABC", LABEL_NAMES, strict=True)):
        cells = [f"frame {c['frame']}, {c['class']} ({'right' if c['right'] else 'wrong'}, {c['earliness']:.2f})"
                 for c in (r["episodes"][e] for r in rules.values())]
        lines.append(f"| {name} | {y} | " + " | ".join(cells) + " |")
    lines += ["", "| rule | accuracy | earliness | harmonic mean | mean delay (s) | "
              + " | ".join(f"cost at alpha {a:g}" for a in M.COST_ALPHAS) + " |",
              "|---|---:|---:|---:|---:|" + "---:|" * len(M.COST_ALPHAS)]
    for tau, r in rules.items():
        costs = " | ".join(f"{1 - r['accuracy'] + a * r['delay']:.4f}" for a in M.COST_ALPHAS)
        lines.append(f"| {_rule_name(tau)} | {r['accuracy']:.4f} | {r['earliness']:.4f} | {r['hm']:.4f} | "
                     f"{r['delay']:.2f} | {costs} |")
    area = m["tau_area"]
    lines.append(f"| area over tau | {area['accuracy']:.4f} | {area['earliness']:.4f} | {area['hm']:.4f} | | "
                 + " | ".join("" for _ in M.COST_ALPHAS) + " |")
    hard = m["hard_accuracy"]
    lines += ["", "| metric | value |", "|---|---:|",
              f"| accuracy_auc spatial | {m['accuracy_auc']['spatial']:.4f} |",
              f"| accuracy_auc temporal | {m['accuracy_auc']['temporal']:.4f} |",
              f"| early-recognition score | {m['early_recognition_score']:.4f} |",
              f"| hard_accuracy spatial / temporal / episode | {hard['spatial']:.4f} / {hard['temporal']:.4f} / "
              f"{hard['episode']:.4f} |",
              f"| commit_accuracy | {m['commit_accuracy']:.4f} |",
              f"| commit_earliness | {m['commit_earliness']:.4f} |",
              f"| commit_hm | {m['commit_hm']:.4f} |",
              *(f"| commit_{k}_tau_area | {v:.4f} |" for k, v in area.items()),
              *(f"| avg_cost_alpha{a:g} | {c:.4f} |" for a, c in m["avg_cost"].items()),
              f"| avg_cost_area | {m['avg_cost_area']:.4f} |"]
    return "\n".join(lines) + "\n"
