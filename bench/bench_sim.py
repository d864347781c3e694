"""Simulation and agent benchmarks (docs/benchmarks.md, section "Simulation and agents").

Measures, on this machine, with torch and numpy on one thread:

* env steps per second of one ``hint/Lab-v0`` env (random actions), as a ratio to real time
  at 10 Hz (1 env step = 0.1 s of simulated time);
* env steps per second of a lockstep batch of 100 episodes (episode-steps per second; ratio to
  real time = simulated seconds per wall second summed over the episodes);
* the 600 x 600 batch (600 episodes of 60 s, physics and behaviour only, fixed random actions,
  no sensors, no policy) in seconds, against the 20 s target;
* the same 600 x 600 batch driven by the shipped SAC policies (batched forward passes), for
  reference;
* the training time of each shipped agent, read from its sidecar JSON.

Run: ``.venv/bin/python bench/bench_sim.py [--quick]``.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np


def one_env(steps: int) -> float:
    """Steps per second of one env with random actions (resets included)."""
    from generator.env import LabEnv

    env = LabEnv("neutral")
    env.reset(seed=0)
    actions = np.random.default_rng(0).uniform(-1, 1, size=(steps, 2)).astype(np.float32)
    start = time.perf_counter()
    for a in actions:
        _, _, terminated, truncated, _ = env.step(a)
        if terminated or truncated:
            env.reset()
    return steps / (time.perf_counter() - start)


def batch_physics(n: int, steps: int) -> float:
    """Wall seconds for ``steps`` lockstep steps of ``n`` episodes with fixed random actions."""
    from generator.batch import LabBatch
    from generator.config import load_config

    batch = LabBatch(load_config(), n)
    batch.reset(np.arange(n) % 3, np.arange(n))
    actions = np.random.default_rng(1).uniform(-1, 1, size=(16, n, 2))
    start = time.perf_counter()
    for k in range(steps):
        batch.step(actions[k % 16])
    return time.perf_counter() - start


def batch_policies(n: int) -> float | None:
    """Wall seconds to record ``n`` 60 s episodes with the shipped SAC policies (None if absent)."""
    from generator.agents import load_policies
    from generator.errors import PolicyError
    from generator.recorder import record_episodes

    try:
        policies = load_policies()
    except PolicyError:
        return None
    start = time.perf_counter()
    record_episodes(np.arange(n) % 3, np.arange(n), policies=policies)
    return time.perf_counter() - start


def training_times() -> dict[str, dict[str, float]]:
    """Steps and training seconds of each shipped agent, from the sidecars."""
    from generator.episodes import INTENTS
    from generator.errors import PolicyError
    from generator.policy_io import read_meta

    out = {}
    for intent in INTENTS:
        try:
            meta = read_meta(intent)
        except PolicyError:
            continue
        out[intent] = {"steps": meta["steps"], "training_s": meta["training_s"],
                       "demonstrations": meta["demonstrations"]}
    return out


def main(argv: list[str] | None = None) -> int:
    """Run the benchmarks and print a JSON summary."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="smaller runs (a smoke test)")
    args = parser.parse_args(argv)
    import torch

    torch.set_num_threads(1)
    rate = 10.0
    single = one_env(1000 if args.quick else 6000)
    n100_steps = 60 if args.quick else 600
    t100 = batch_physics(100, n100_steps)
    big_n, big_steps = (60, 60) if args.quick else (600, 600)
    t600 = batch_physics(big_n, big_steps)
    policy_s = None if args.quick else batch_policies(600)
    result = {
        "one_env_steps_per_s": round(single), "one_env_x_real_time": round(single / rate, 1),
        "batch100_episode_steps_per_s": round(100 * n100_steps / t100),
        "batch100_x_real_time": round(100 * n100_steps / t100 / rate, 1),
        "batch100_speedup_vs_one_env": round(100 * n100_steps / t100 / single, 2),
        f"batch{big_n}x{big_steps}_physics_s": round(t600, 2), "target_600x600_s": 20.0,
        "batch600_sac_record_s": None if policy_s is None else round(policy_s, 2),
        "training": training_times(),
    }
    print(json.dumps(result, indent=2))
    return 0


if __name__ == "__main__":
    sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    sys.exit(main())
