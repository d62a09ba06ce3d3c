"""Throughput of the gallery environments, every row measured in the same run (``vl-gym bench``).

    vl-gym bench [--quick] [--json FILE]

Rows: the native vector env at B = 1, 64, 1024, 8192 with 1 and 2 threads (and at the
largest B with 2 threads twice more: its galleries drawn from a pool of B built beforehand, so
that a reset builds none, though rows then also share galleries and so cache (``benches/resets.py``
separates the two); and its episodes never ending: no autoresets, though its agents also leave
the gallery, so that row differs from the default by more than the resets), gymnasium's
``SyncVectorEnv`` and ``AsyncVectorEnv`` over single envs at B = 64, the NumPy reference
(``benches/numpy_reference.py``, checked against the core first) at B = 8192, and stable-baselines3 PPO
training throughput on the native ``VecEnv`` against SB3's ``SubprocVecEnv`` over single envs
(``--no-sb3`` skips those). Each rate is env steps per
second (one env step = ``frame_skip`` simulator steps) with uniform random actions drawn
before timing. ``--quick`` drops B = 8192 and times each row for a shorter while.
"""

from __future__ import annotations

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


# Episodes that never end: the same env without autoresets (its agents also leave the gallery).
NO_RESETS = {"terminate_on_collision": False, "max_episode_steps": 10**8}


def native(num_envs: int, threads: int, seconds: float, **config: Any) -> float:
    env = gym.make_vec(
        ENV_ID, num_envs=num_envs, vectorization_mode="vector_entry_point", num_threads=threads, **config
    )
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


def ppo_rate(kind: str, num_envs: int, timesteps: int) -> tuple[float, float]:
    """(env steps/s, share of wall time in env.step) of SB3 PPO learning on `kind` envs."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env as sb3_make_vec_env
    from stable_baselines3.common.logger import Logger
    from stable_baselines3.common.vec_env import SubprocVecEnv

    from ..sb3 import make_vec_env
    from .train_envs import timed

    if kind == "native":
        env = make_vec_env(ENV_ID, n_envs=num_envs, seed=0)
    else:
        env = sb3_make_vec_env(ENV_ID, n_envs=num_envs, seed=0, vec_env_cls=SubprocVecEnv)
    timer = timed(env)
    model = PPO("MlpPolicy", timer, n_steps=128, batch_size=1024, n_epochs=5, device="cpu", seed=0, verbose=0)
    model.set_logger(Logger(None, []))  # SB3's default logger would leave a folder in the temp dir
    start = time.perf_counter()
    model.learn(total_timesteps=timesteps)
    wall = time.perf_counter() - start
    env.close()
    return timer.steps / wall, timer.seconds / wall


def numpy_reference_module():
    """``benches/numpy_reference.py`` of the source tree (it is not installed with the package)."""
    import importlib.util
    from pathlib import Path

    for root in (Path.cwd(), Path(__file__).resolve().parents[2]):
        path = root / "benches" / "numpy_reference.py"
        if path.exists():
            spec = importlib.util.spec_from_file_location("numpy_reference", path)
            mod = importlib.util.module_from_spec(spec)
            spec.loader.exec_module(mod)
            return mod
    return None


def numpy_rows(num_envs: int, seconds: float) -> dict[str, float]:
    """The Rust core and the NumPy reference side by side on the same task (paper's gallery,
    no resets), after checking that the reference reproduces the core's trajectories."""
    ref = numpy_reference_module()
    if ref is None:
        print("NumPy reference rows skipped: run from the source tree (benches/numpy_reference.py)", flush=True)
        return {}
    err = ref.check_against_core()
    if not err <= 1e-9:
        raise RuntimeError(f"the NumPy reference differs from the core by {err:.3g} m; not timing it")
    res = ref.main(["--num-envs", str(num_envs), "--seconds", str(seconds)])
    return {
        f"core, paper gallery, no resets, B={num_envs}": res["rust_env_steps_per_s"],
        f"NumPy reference, same task, B={num_envs}": res["numpy_env_steps_per_s"],
    }


def run(quick: bool = False, seconds: float | None = None, sb3: bool = True) -> dict[str, Any]:
    """All rows; returns them with the machine and the ratios that compare them."""
    import vl_gym  # noqa: F401 - registers the env ids

    secs = seconds if seconds is not None else (0.5 if quick else 2.0)
    sizes = (1, 64, 1024) if quick else (1, 64, 1024, 8192)
    rows: dict[str, float] = {}
    for b in sizes:
        for threads in (1, 2):
            key = f"native B={b} threads={threads}"
            rows[key] = native(b, threads, secs)
            print(f"{key:<46} {rows[key]:>12,.0f} env steps/s", flush=True)
    big = sizes[-1]
    pooled = f"native B={big} threads=2, a pool of {big} galleries"
    rows[pooled] = native(big, 2, secs, gallery=f"pool:{big}")
    no_resets = f"native B={big} threads=2, episodes never end"
    rows[no_resets] = native(big, 2, secs, **NO_RESETS)
    for key in (pooled, no_resets):
        print(f"{key:<46} {rows[key]:>12,.0f} env steps/s", flush=True)
    for mode in ("sync", "async"):
        key = f"gymnasium {mode.capitalize()}VectorEnv B=64"
        rows[key] = python_vectorised(mode, 64, secs)
        print(f"{key:<46} {rows[key]:>12,.0f} env steps/s", flush=True)
    best64 = max(rows["native B=64 threads=1"], rows["native B=64 threads=2"])
    b_np = 1024 if quick else 8192
    rows.update(numpy_rows(b_np, secs))
    shares: dict[str, float] = {}
    if sb3:
        steps = 16 * 128 * (4 if quick else 16)
        for kind in ("native", "subproc"):
            key = f"SB3 PPO on {'native VecEnv' if kind == 'native' else 'SubprocVecEnv'}, 16 envs"
            rows[key], shares[key] = ppo_rate(kind, 16, steps)
            print(
                f"{key:<46} {rows[key]:>12,.0f} env steps/s ({100 * shares[key]:.1f}% of wall time in the env)",
                flush=True,
            )
    ratios = {
        f"native B={big} threads=2: autoreset / episodes never end": rows[f"native B={big} threads=2"]
        / rows[no_resets],
        f"native B={big} threads=2: galleries built at reset / from a pool": rows[f"native B={big} threads=2"]
        / rows[pooled],
        "native B=64 / SyncVectorEnv B=64": best64 / rows["gymnasium SyncVectorEnv B=64"],
        "native B=64 / AsyncVectorEnv B=64": best64 / rows["gymnasium AsyncVectorEnv B=64"],
    }
    if f"NumPy reference, same task, B={b_np}" in rows:
        ratios[f"core / NumPy reference, B={b_np}"] = (
            rows[f"core, paper gallery, no resets, B={b_np}"] / rows[f"NumPy reference, same task, B={b_np}"]
        )
    if sb3:
        ratios["PPO native / PPO SubprocVecEnv"] = (
            rows["SB3 PPO on native VecEnv, 16 envs"] / rows["SB3 PPO on SubprocVecEnv, 16 envs"]
        )
    return {
        "date": time.strftime("%Y-%m-%d %H:%M"),
        "machine": f"{platform.machine()}, {os.cpu_count()} cores, "
        f"{platform.python_implementation()} {platform.python_version()}",
        "seconds_per_row": secs,
        "env_steps_per_s": rows,
        "env_share_of_wall_time_in_training": shares,
        "ratios": ratios,
    }


def plot(result: dict[str, Any], path: str) -> None:
    """Env steps/s against B for the native vector env (1 and 2 threads), with the Python
    vector envs at B = 64 as points."""
    from .plots import pyplot

    plt = pyplot()
    rows = result["env_steps_per_s"]
    fig, ax = plt.subplots(figsize=(6.5, 4))
    for threads in (1, 2):
        pts = sorted(
            (int(k.split("B=")[1].split()[0]), v)
            for k, v in rows.items()
            if k.startswith("native") and k.endswith(f"threads={threads}")
        )
        ax.plot([b for b, _ in pts], [v for _, v in pts], "o-", label=f"native, {threads} thread(s)")
    for k, v in rows.items():
        if k.endswith("episodes never end"):
            ax.plot([int(k.split("B=")[1].split()[0])], [v], "x", label="native, 2 threads, no resets")
        if k.endswith("galleries"):
            ax.plot([int(k.split("B=")[1].split()[0])], [v], "+", label="native, 2 threads, a pool of B galleries")
    for k, marker in (("gymnasium SyncVectorEnv B=64", "s"), ("gymnasium AsyncVectorEnv B=64", "^")):
        if k in rows:
            ax.plot([64], [rows[k]], marker, label=k.replace(" B=64", ""))
    ax.set_xscale("log", base=2)
    ax.set_yscale("log")
    ax.set_xlabel("batch size B")
    ax.set_ylabel("env steps/s (random actions)")
    ax.set_title(f"gallery env throughput, {result['machine']}", fontsize=9)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
