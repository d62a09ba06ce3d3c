"""Throughput of the gallery environments, every row measured in the same run (``vl-gym bench``).

    vl-gym bench [--quick] [--json FILE]

Rows: the native vector env at B = 1, 64, 1024, 8192 with 1 and 2 threads, and gymnasium's
``SyncVectorEnv`` and ``AsyncVectorEnv`` over single envs at B = 64. Each rate is env steps per
second (one env step = ``frame_skip`` simulator steps) with uniform random actions drawn
before timing. ``--quick`` drops B = 8192 and times each row for a shorter while.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from typing import Any

import gymnasium as gym
import numpy as np

ENV_ID = "vl_gym/Gallery-v0"


def rate(env, seconds: float, seed: int = 0) -> float:
    """Env steps per second of ``env.step`` with pre-drawn random actions, over ``seconds``."""
    rng = np.random.default_rng(seed)
    actions = [rng.uniform(-1, 1, env.action_space.shape).astype(np.float32) for _ in range(16)]
    env.reset(seed=seed)
    env.step(actions[0])  # warm up
    steps, i, start = 0, 0, time.perf_counter()
    while True:
        env.step(actions[i % len(actions)])
        i += 1
        steps += env.num_envs
        elapsed = time.perf_counter() - start
        if elapsed >= seconds:
            return steps / elapsed


def native(num_envs: int, threads: int, seconds: float) -> float:
    env = gym.make_vec(ENV_ID, num_envs=num_envs, vectorization_mode="vector_entry_point", num_threads=threads)
    try:
        return rate(env, seconds)
    finally:
        env.close()


def python_vectorised(mode: str, num_envs: int, seconds: float) -> float:
    env = gym.make_vec(ENV_ID, num_envs=num_envs, vectorization_mode=mode)
    try:
        return rate(env, seconds)
    finally:
        env.close()


def run(quick: bool = False, seconds: float | None = None) -> dict[str, Any]:
    """All rows; returns them with the machine and the ratios that compare them."""
    import vl_gym  # noqa: F401 - registers the env ids

    secs = seconds if seconds is not None else (0.5 if quick else 2.0)
    sizes = (1, 64, 1024) if quick else (1, 64, 1024, 8192)
    rows: dict[str, float] = {}
    for b in sizes:
        for threads in (1, 2):
            key = f"native B={b} threads={threads}"
            rows[key] = native(b, threads, secs)
            print(f"{key:<36} {rows[key]:>12,.0f} env steps/s", flush=True)
    for mode in ("sync", "async"):
        key = f"gymnasium {mode.capitalize()}VectorEnv B=64"
        rows[key] = python_vectorised(mode, 64, secs)
        print(f"{key:<36} {rows[key]:>12,.0f} env steps/s", flush=True)
    best64 = max(rows["native B=64 threads=1"], rows["native B=64 threads=2"])
    return {
        "date": time.strftime("%Y-%m-%d %H:%M"),
        "machine": f"{platform.machine()}, {os.cpu_count()} cores, {platform.python_implementation()} {platform.python_version()}",
        "seconds_per_row": secs,
        "env_steps_per_s": rows,
        "ratios": {
            "native B=64 / SyncVectorEnv B=64": best64 / rows["gymnasium SyncVectorEnv B=64"],
            "native B=64 / AsyncVectorEnv B=64": best64 / rows["gymnasium AsyncVectorEnv B=64"],
        },
    }


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="vl-gym bench", description=__doc__.split("\n\n")[0])
    p.add_argument("--quick", action="store_true", help="fewer, shorter rows")
    p.add_argument("--seconds", type=float, help="time per row (default 2, or 0.5 with --quick)")
    p.add_argument("--json", help="also write the results to this file")
    a = p.parse_args(argv)
    if a.seconds is not None and not a.seconds > 0:
        raise ValueError(f"--seconds: must be > 0, got {a.seconds}")
    result = run(a.quick, a.seconds)
    for k, v in result["ratios"].items():
        print(f"{k}: {v:.1f}x")
    if a.json:
        with open(a.json, "w") as f:
            json.dump(result, f, indent=2)
    return 0
