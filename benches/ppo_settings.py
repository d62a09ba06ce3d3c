"""End-to-end PPO env steps/s of `configs/train/ppo_scratch.toml` against the settings that share
the 2 cores: envs per batch, env threads, torch threads and n_steps.

    .venv/bin/python benches/ppo_settings.py [--steps 65536] [--json benches/ppo_settings.json]

Each setting trains PPO (the config's policy, normalisation and algo_kwargs, periodic evaluation
and checkpoints off) for ``--steps`` env steps in its own process, as torch fixes its thread
count at first use; the grid runs twice, the second time in reverse order, and each setting's
figure is the better of its two runs (the machine is shared and drifts). Prints env steps/s and
the env's share of wall time per setting, best first.
"""

from __future__ import annotations

import argparse
import itertools
import json
import subprocess
import sys
import tempfile
from pathlib import Path

CONFIG = Path(__file__).resolve().parents[1] / "configs" / "train" / "ppo_scratch.toml"
GRID = {"num_envs": [16, 32, 64], "env_threads": [1, 2], "torch_threads": [1, 2], "n_steps": [128, 256]}


def one(num_envs: int, env_threads: int, torch_threads: int, n_steps: int, steps: int) -> dict:
    """Train one setting in this process; its summary."""
    import torch

    from vl_gym.config import read_config_file
    from vl_gym.lab.train import train
    from vl_gym.lab.train_config import load_train_config

    torch.set_num_threads(torch_threads)
    kwargs = {**read_config_file(CONFIG)["algo_kwargs"], "n_steps": n_steps}
    with tempfile.TemporaryDirectory() as runs:
        cfg = load_train_config(
            CONFIG,
            name="settings",
            runs_dir=runs,
            num_envs=num_envs,
            num_threads=env_threads,
            total_timesteps=steps,
            algo_kwargs=kwargs,
            eval={"freq_steps": 10**9},
            checkpoint_freq_steps=10**9,
        )
        run = train(cfg, progress=False)
        return json.loads((run / "summary.json").read_text())


def main(argv: list[str] | None = None) -> list[dict]:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--steps", type=int, default=65_536, help="env steps per setting and run")
    p.add_argument("--json", type=Path, help="write the results here")
    p.add_argument("--one", nargs=4, type=int, help=argparse.SUPPRESS)  # a child process's setting
    a = p.parse_args(argv)
    if a.one:
        print(json.dumps(one(*a.one, a.steps)))
        return []
    settings = list(itertools.product(*GRID.values()))
    best: dict[tuple, dict] = {}
    for rnd, order in enumerate((settings, settings[::-1])):
        for k, s in enumerate(order):
            cmd = [sys.executable, __file__, "--steps", str(a.steps), "--one", *map(str, s)]
            out = subprocess.run(cmd, capture_output=True, text=True, check=True).stdout
            r = json.loads(out.strip().splitlines()[-1])
            if s not in best or r["env_steps_per_s"] > best[s]["env_steps_per_s"]:
                best[s] = r
            rate = f"{r['env_steps_per_s']:,.0f} env steps/s"
            print(f"round {rnd + 1}, {k + 1}/{len(order)}: {dict(zip(GRID, s))} {rate}", flush=True)
    rows = [{**dict(zip(GRID, s)), **r} for s, r in best.items()]
    rows.sort(key=lambda r: -r["env_steps_per_s"])
    print("\n| envs | env threads | torch threads | n_steps | env steps/s | env share |")
    print("|---:|---:|---:|---:|---:|---:|")
    for r in rows:
        print(
            f"| {r['num_envs']} | {r['env_threads']} | {r['torch_threads']} | {r['n_steps']} "
            f"| {r['env_steps_per_s']:,.0f} | {100 * r['env_share_of_wall_time']:.1f} % |"
        )
    if a.json:
        a.json.write_text(json.dumps({"steps": a.steps, "config": CONFIG.name, "rows": rows}, indent=2))
    return rows


if __name__ == "__main__":
    main()
