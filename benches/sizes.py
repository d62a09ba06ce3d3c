"""Construction and step time against each size a user controls: agents, look-ahead stations,
wall points, envs in a batch and broadcast-delay steps. For each size, the time at each value
and the log-log slope between the two largest (1: linear; 2: quadratic).

    .venv/bin/python benches/sizes.py [--repeats 3]
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

import vl_gym

FAR = 4000.0  # walls far enough for a formation of 10^5 agents across the start line


def open_walls(points: int = 2) -> dict:
    xs = np.linspace(-10.0, 60.0, points)
    wiggle = 0.01 * np.sin(np.arange(points))  # vertices that are not collinear
    upper = [[float(x), FAR + float(w)] for x, w in zip(xs, wiggle)]
    lower = [[float(x), -FAR - float(w)] for x, w in zip(xs, wiggle)]
    return {
        "kind": "walls",
        "walls": [{"points": upper, "solid": "left"}, {"points": lower, "solid": "right"}],
        "centerline": [[0.0, 0.0], [50.0, 0.0]],
    }


def two_links(n: int) -> dict:
    h = n // 2
    links = [{"agents": list(range(h + 1)), "spacing_m": 0.07}, {"agents": list(range(h, n)), "spacing_m": 0.07}]
    return {"n_agents": n, "links": links}


def delayed(steps: int) -> dict:
    return {"dt": 1e-3, "disturbances": {"broadcast_delay_s": steps * 1e-3}}


SIZES = {
    "agents": ([100, 1_000, 10_000, 100_000], lambda n: ({"linkage": two_links(n), "gallery": open_walls()}, 1)),
    "stations": ([1, 4, 16, 64], lambda n: ({"sensing": {"stations_m": list(np.linspace(-0.4, 2.0, n))}}, 1)),
    "wall points": ([10, 100, 1_000, 10_000], lambda n: ({"gallery": open_walls(n // 2)}, 1)),
    "envs": ([16, 64, 256, 1_024], lambda n: ({}, n)),
    "delay steps": ([10, 100, 1_000, 10_000], lambda n: (delayed(n), 1)),
}


def timed(kwargs: dict, num_envs: int, steps: int = 20) -> tuple[float, float]:
    """(seconds to build and reset, seconds per step) of a batch."""
    kwargs = {"memory_budget_mb": 1e5, **kwargs}
    t = time.perf_counter()
    env = vl_gym.GalleryVectorEnv(num_envs, num_threads=1, autoreset_mode="same_step", **kwargs)
    env.reset(seed=0)
    built = time.perf_counter() - t
    actions = np.zeros(env.action_space.shape, np.float32)
    t = time.perf_counter()
    for _ in range(steps):
        env.step(actions)
    return built, (time.perf_counter() - t) / steps


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3, help="runs per point; the fastest counts")
    args = ap.parse_args()
    print("| size | value | build + reset (ms) | step (ms) |")
    print("|---|---:|---:|---:|")
    slopes = []
    for name, (values, make) in SIZES.items():
        rows = []
        for v in values:
            runs = [timed(*make(v)) for _ in range(args.repeats)]
            built, step = min(r[0] for r in runs), min(r[1] for r in runs)
            rows.append((v, built, step))
            print(f"| {name} | {v:,} | {1e3 * built:.1f} | {1e3 * step:.3f} |", flush=True)
        (v0, b0, s0), (v1, b1, s1) = rows[-2], rows[-1]
        k = math.log(v1 / v0)
        slopes.append((name, math.log(b1 / b0) / k, math.log(s1 / s0) / k))
    print("\n| size | slope of build + reset | slope of step |\n|---|---:|---:|")
    for name, b, s in slopes:
        print(f"| {name} | {b:.2f} | {s:.2f} |")


if __name__ == "__main__":
    main()
