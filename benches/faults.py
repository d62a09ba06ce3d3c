"""Faults under load: a million env steps with every fault class on at random severities (no NaN,
no infinity, no panic), and the cost of the faults in env steps/s, side by side.

    .venv/bin/python benches/faults.py [--steps 1e6] [--configs 16] [--json benches/faults.json]

(a) ``--configs`` vector envs of 64, each with its own disturbances: every fault class of
``vl_gym.lab.robustness.FAULTS`` at a severity drawn uniformly between none and its high level (all
classes at once), random galleries, ``terminate_on_collision=False``, random actions; every
observation, reward and info value is checked finite after every step. (b) B = 256 with no
disturbance and with every fault class at its mid severity, stepped in alternating rounds of
the same length, so that both see the same machine; the ratio is the cost.
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np

import vl_gym
from vl_gym.lab.robustness import FAULTS


def random_faults(rng: np.random.Generator) -> dict:
    """Every fault class at once, each numeric setting scaled by a uniform draw in [0, 1] of its high level."""
    d: dict = {}
    for levels in FAULTS.values():
        high = levels[-1]
        u = rng.uniform()
        for k, v in high.items():
            if k == "failures":
                d[k] = v[: int(rng.integers(0, len(v) + 1))]
            elif k in ("speed_limit_mps", "accel_limit_mps2"):
                d[k] = v / max(u, 0.05)  # a low limit is the severe one
            elif isinstance(v, list):
                d[k] = [u * x for x in v]
            else:
                d[k] = u * v
    return d


def all_at(level: int) -> dict:
    """Every fault class at severity ``level`` (0 low, 1 mid, 2 high), all at once."""
    d: dict = {}
    for levels in FAULTS.values():
        d.update(levels[level])
    return d


def soak(steps: int, configs: int, seed: int) -> dict:
    rng = np.random.default_rng(seed)
    envs = [
        vl_gym.GalleryVectorEnv(64, num_threads=1, terminate_on_collision=False, disturbances=random_faults(rng))
        for _ in range(configs)
    ]
    bad = 0
    done = 0
    ended = 0
    t0 = time.perf_counter()
    for i, env in enumerate(envs):
        env.reset(seed=seed + 1000 * i)
    while done < steps:
        for env in envs:
            a = rng.uniform(-1, 1, env.action_space.shape).astype(np.float32)
            obs, rew, term, trunc, info = env.step(a)
            finite = np.isfinite(obs).all() and np.isfinite(rew).all()
            finite &= all(
                np.isfinite(v).all()
                for k, v in info.items()
                if not k.startswith("_") and k not in ("final_obs", "final_info")
            )
            bad += not finite
            done += env.num_envs
            ended += int((term | trunc).sum())
        if done % (steps // 10 + 1) < configs * 64:
            print(f"(a) {done:>9,} env steps, {ended:,} episodes ended, non-finite steps {bad}", flush=True)
    return {"env_steps": done, "episodes_ended": ended, "non_finite_steps": bad, "seconds": time.perf_counter() - t0}


def cost(rounds: int, steps_per_round: int, seed: int) -> dict:
    """env steps/s of B = 256 without faults and with every fault at mid severity, alternating."""
    rng = np.random.default_rng(seed)
    envs = {
        "off": vl_gym.GalleryVectorEnv(256, terminate_on_collision=False),
        "all faults (mid)": vl_gym.GalleryVectorEnv(256, terminate_on_collision=False, disturbances=all_at(1)),
    }
    actions = [rng.uniform(-1, 1, (256, 4)).astype(np.float32) for _ in range(16)]
    secs = dict.fromkeys(envs, 0.0)
    for name, env in envs.items():
        env.reset(seed=seed)
    for _ in range(rounds):
        for name, env in envs.items():
            t = time.perf_counter()
            for k in range(steps_per_round):
                env.step(actions[k % 16])
            secs[name] += time.perf_counter() - t
    n = rounds * steps_per_round * 256
    rates = {name: n / s for name, s in secs.items()}
    return {"env_steps_per_s": rates, "ratio_off_over_faults": rates["off"] / rates["all faults (mid)"]}


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--steps", type=float, default=1e6)
    p.add_argument("--configs", type=int, default=16)
    p.add_argument("--rounds", type=int, default=6)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--json", default="benches/faults.json")
    args = p.parse_args()
    a = soak(int(args.steps), args.configs, args.seed)
    print(f"(a) {a['env_steps']:,} env steps in {a['seconds']:.0f} s: {a['non_finite_steps']} non-finite steps")
    b = cost(args.rounds, 200, args.seed)
    for name, r in b["env_steps_per_s"].items():
        print(f"(b) {name:<17} {r:>10,.0f} env steps/s")
    print(f"(b) faults cost: {b['ratio_off_over_faults']:.2f}x")
    with open(args.json, "w") as f:
        json.dump({"soak": a, "cost": b, "date": time.strftime("%Y-%m-%d %H:%M")}, f, indent=2)
    return 1 if a["non_finite_steps"] else 0


if __name__ == "__main__":
    sys.exit(main())
