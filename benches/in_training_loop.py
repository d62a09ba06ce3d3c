"""What a native batch step costs inside a training loop, not only back to back.

    .venv/bin/python benches/in_training_loop.py [--num-envs 16] [--steps 2000] [--threads 0]

Times the Rust batch step of the SB3 adapter (`vl_gym.sb3.make_vec_env`) in four settings:
back to back; right after a PPO policy's forward pass (PyTorch's threads may still be
spinning); after 100 us of other Python work; after writing 16 MB of other memory. Each
setting runs twice, alternating, as the machine drifts.
"""

from __future__ import annotations

import argparse
import time

import numpy as np


def main(argv: list[str] | None = None) -> dict[str, list[float]]:
    import torch
    from stable_baselines3 import PPO

    from vl_gym.sb3 import make_vec_env

    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--num-envs", type=int, default=16)
    p.add_argument("--steps", type=int, default=2000)
    p.add_argument("--threads", type=int, default=0, help="env threads (0: one per core)")
    a = p.parse_args(argv)
    env = make_vec_env("vl_gym/Gallery-v0", a.num_envs, seed=0, vec_env_kwargs={"num_threads": a.threads})
    model = PPO("MlpPolicy", env, device="cpu", seed=0, verbose=0)
    obs = env.reset()
    actions = np.random.default_rng(0).uniform(-1, 1, (a.num_envs, 4)).astype(np.float32)
    other_memory = np.ones(16 << 20 >> 3)

    def before_step(setting: str) -> None:
        if setting == "after a policy forward pass":
            with torch.no_grad():
                model.policy(torch.as_tensor(obs))
        elif setting == "after 100 us of other work":
            t = time.perf_counter()
            while time.perf_counter() - t < 100e-6:
                pass
        elif setting == "after writing 16 MB":
            other_memory[::8] += 1.0

    settings = ("back to back", "after a policy forward pass", "after 100 us of other work", "after writing 16 MB")
    result: dict[str, list[float]] = {s: [] for s in settings}
    for _ in range(2):
        for s in settings:
            spent = 0.0
            for _ in range(a.steps):
                before_step(s)
                t = time.perf_counter()
                env.batch.step(actions)
                spent += time.perf_counter() - t
            result[s].append(spent / a.steps * 1e6)
    print(f"native batch step, {a.num_envs} envs, {env.core.num_threads} threads (us per batch step, two rounds):")
    for s, v in result.items():
        print(f"  {s:<30} {v[0]:7.0f} {v[1]:7.0f}")
    return result


if __name__ == "__main__":
    main()
