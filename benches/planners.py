"""What the analytic planners cost: env steps/s of each driving B native envs on the default
run's training galleries (difficulty 0.25..1), the planner's own rate (observations labelled
per second, its ``predict`` alone), and the corridor the oracle plans from, per gallery. The
oracle is DAgger's teacher, so its rate bounds the imitation phase.

    python benches/planners.py [--envs 64] [--steps 300]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from vl_gym.baselines import GeometricPlanner, OraclePlanner, PaperSchedule
from vl_gym.sb3 import GallerySB3VecEnv

GALLERY = {"kind": "random", "difficulty": 0.25, "difficulty_max": 1.0}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--envs", type=int, default=64)
    ap.add_argument("--steps", type=int, default=300)
    args = ap.parse_args()
    env = GallerySB3VecEnv(args.envs, gallery=GALLERY)
    env.seed(0)
    env.reset()
    t = time.perf_counter()
    for i in range(args.envs):
        env.core.corridor(i, 0.02)
    print(f"corridor (2 cm stations): {1e3 * (time.perf_counter() - t) / args.envs:.2f} ms per gallery")
    for planner in (PaperSchedule, GeometricPlanner, OraclePlanner):
        env.seed(0)
        obs = env.reset()
        policy = planner(env)
        episodes = successes = 0
        t = time.perf_counter()
        predicting = 0.0
        for _ in range(args.steps):
            t0 = time.perf_counter()
            act, _ = policy.predict(obs)
            predicting += time.perf_counter() - t0
            obs, _, dones, infos = env.step(act)
            for i in np.flatnonzero(dones):
                episodes += 1
                successes += infos[i]["is_success"]
        rate = args.envs * args.steps / (time.perf_counter() - t)
        own = args.envs * args.steps / predicting
        print(
            f"{planner.__name__:<17} {rate:>9,.0f} env steps/s, {own:>11,.0f} observations/s labelled "
            f"({successes}/{episodes} episodes ended in success)"
        )


if __name__ == "__main__":
    main()
