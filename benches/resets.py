"""What autoresets cost a batch: the native vector env stepped with episodes that end and are
reset within the step, side by side with the same env drawing its galleries from a pool built
beforehand, and with the same env whose episodes never end.

    .venv/bin/python benches/resets.py [--envs 64 1024 8192] [--threads 2] [--rounds 8] [--seconds 2]

- "autoreset": the default env config (random galleries, a new one built at every reset;
  random actions, so an episode ends about every hundred env steps, mostly by collision);
- "pool": the same with ``gallery="pool:B"`` (B random galleries built when the env is made, one
  drawn per episode): the same resets, but none builds a gallery. Rows then share galleries
  (about 63 % of the pool is in use at a time), so their data take less cache;
- "pool 8B": a pool of 8 B (at most 65,536), so that nearly every row has a gallery of its own:
  against "autoreset", what building the galleries at reset costs;
- "no resets": the default with ``terminate_on_collision=False`` and ``max_episode_steps`` beyond
  the run. Its agents also leave the gallery, so it differs from "autoreset" by more than resets.

The four are stepped in rotating rounds of equal length, so that all see the same machine;
each row gives the medians and the ratios of the medians to "autoreset".
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import numpy as np

import vl_gym
from vl_gym.lab.bench import NO_RESETS


def timed_round(env, actions: list[np.ndarray], seconds: float) -> tuple[float, int]:
    """(env steps/s, episodes ended) over about ``seconds`` of ``env.step``."""
    steps = ended = i = 0
    start = time.perf_counter()
    while time.perf_counter() - start < seconds:
        _, _, term, trunc, _ = env.step(actions[i % len(actions)])
        ended += int((term | trunc).sum())
        steps += env.num_envs
        i += 1
    return steps / (time.perf_counter() - start), ended


def compare(num_envs: int, threads: int, rounds: int, seconds: float) -> dict:
    envs = {
        "autoreset": vl_gym.GalleryVectorEnv(num_envs, num_threads=threads),
        "pool": vl_gym.GalleryVectorEnv(num_envs, num_threads=threads, gallery=f"pool:{num_envs}"),
        "pool 8B": vl_gym.GalleryVectorEnv(num_envs, num_threads=threads, gallery=f"pool:{min(8 * num_envs, 65536)}"),
        "no resets": vl_gym.GalleryVectorEnv(num_envs, num_threads=threads, **NO_RESETS),
    }
    rng = np.random.default_rng(0)
    actions = [rng.uniform(-1, 1, envs["autoreset"].action_space.shape).astype(np.float32) for _ in range(16)]
    rates: dict[str, list[float]] = {k: [] for k in envs}
    ended = dict.fromkeys(envs, 0)
    steps = dict.fromkeys(envs, 0.0)
    for k, env in envs.items():
        env.reset(seed=0)
        timed_round(env, actions, 0.2)  # warm up
    for r in range(rounds):
        for k in list(envs)[r % len(envs) :] + list(envs)[: r % len(envs)]:
            rate, n = timed_round(envs[k], actions, seconds)
            rates[k].append(rate)
            ended[k] += n
            steps[k] += rate * seconds
    for env in envs.values():
        env.close()
    med = {k: statistics.median(v) for k, v in rates.items()}
    row = {
        "num_envs": num_envs,
        "threads": threads,
        "env_steps_per_s": med,
        "runs": rates,
        "resets_per_1000_env_steps": {k: 1000 * ended[k] / steps[k] for k in envs},
        "ratio_over_autoreset": {k: med[k] / med["autoreset"] for k in envs},
    }
    per_1000 = row["resets_per_1000_env_steps"]
    print(
        f"B={num_envs:>5} threads={threads}: autoreset {med['autoreset']:>10,.0f} env steps/s "
        f"({per_1000['autoreset']:.1f} resets per 1000 env steps); "
        + ", ".join(f"{k} {med[k]:,.0f} ({row['ratio_over_autoreset'][k]:.3f}x)" for k in list(envs)[1:]),
        flush=True,
    )
    return row


def main(argv: list[str] | None = None) -> list[dict]:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--envs", type=int, nargs="+", default=[64, 1024, 8192])
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--rounds", type=int, default=8)
    p.add_argument("--seconds", type=float, default=2.0)
    p.add_argument("--json", default=None, help="write the rows here")
    a = p.parse_args(argv)
    rows = [compare(b, a.threads, a.rounds, a.seconds) for b in a.envs]
    if a.json:
        with open(a.json, "w") as f:
            json.dump(rows, f, indent=1)
    return rows


if __name__ == "__main__":
    main()
