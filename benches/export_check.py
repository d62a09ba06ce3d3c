"""How closely the exported graph acts as the policy it came from: the shipped policy (the default
training run) and the export test's three runs (PPO, PPO on the 3-link env, SAC; untrained, output
layers scaled so that actions reach their bounds), each on observations of its own episodes.
Prints the largest difference of ONNX Runtime from SB3's ``predict``, of the core's reader of the
graph (``vl_gym.policy.rust_actions``, what flies it in the simulator) from ONNX Runtime and from
SB3, and the core's time per action, one observation row at a time.

    .venv/bin/python benches/export_check.py [--obs 4096]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from vl_gym import OnnxPolicy
from vl_gym.lab.evaluate import LearnedPolicy
from vl_gym.lab.export import episode_observations, export
from vl_gym.policy import pretrained_dir, rust_actions

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "python"))
from test_export import saved_run  # noqa: E402  (the export test's runs)


def differences(model: Path, graph: Path, n: int) -> tuple[float, float, float, float]:
    sb3, ort = LearnedPolicy(model), OnnxPolicy(graph)
    obs = episode_observations(sb3, ort.env_config, n, num_envs=8, seed=101)
    a, b = sb3.predict(obs)[0], ort.predict(obs)[0]
    start = time.perf_counter()
    c = rust_actions(graph, obs)
    per_row_us = (time.perf_counter() - start) / n * 1e6
    return float(np.abs(b - a).max()), float(np.abs(c - b).max()), float(np.abs(c - a).max()), per_row_us


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--obs", type=int, default=4096, help="observations per run (default 4096)")
    n = p.parse_args().obs
    print("| run | observations | ONNX Runtime vs SB3 | core vs ONNX Runtime | core vs SB3 | core, µs per row |")
    print("|---|---:|---:|---:|---:|---:|")
    shipped = pretrained_dir()
    rows = [("shipped (default run, trained)", shipped / "model.zip", shipped / "policy.onnx")]
    with tempfile.TemporaryDirectory() as tmp:
        for name, algo, env in [("PPO", "ppo", {}), ("PPO, 3-link", "ppo", {"linkage": "3link"}), ("SAC", "sac", {})]:
            folder = Path(tmp) / name.replace(", ", "_")
            folder.mkdir()
            model, _ = saved_run(folder, algo, **env)
            export(model, folder / "policy.onnx", check_observations=64)
            rows.append((f"{name} (the export test's)", model, folder / "policy.onnx"))
        for name, model, graph in rows:
            d = differences(model, graph, n)
            print(f"| {name} | {n} | " + " | ".join(f"{x:.1e}" for x in d[:3]) + f" | {d[3]:.0f} |", flush=True)


if __name__ == "__main__":
    main()
