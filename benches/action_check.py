"""The facade's action check as it was (numpy calls only) against now (a plain-Python finiteness
test for small float32 actions), side by side: env steps/s of a single env, the native vector
env at B = 1 and SyncVectorEnv at B = 64, 6 alternating rounds of 1 s, medians.

    .venv/bin/python benches/action_check.py
"""

import statistics
import time

import gymnasium as gym
import numpy as np

import vl_gym  # noqa: F401 - registers the env ids
import vl_gym.envs as E


def old_check(action, shape):
    """The check before: dtype, shape, finiteness and the clip, each a numpy call."""
    a = np.asarray(action)
    if a.dtype.kind != "f":
        raise ValueError(f"action dtype must be floating point, got {a.dtype}")
    if a.shape != shape:
        raise ValueError(f"action shape must be {shape}, got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError("non-finite")
    return np.ascontiguousarray(np.clip(a, -1.0, 1.0), dtype=np.float32)


new_check = E.check_action
envs = {
    "single env (gym.make)": gym.make("vl_gym/Gallery-v0"),
    "native vector B=1": gym.make_vec(
        "vl_gym/Gallery-v0", num_envs=1, vectorization_mode="vector_entry_point", num_threads=1
    ),
    "SyncVectorEnv B=64": gym.make_vec("vl_gym/Gallery-v0", num_envs=64, vectorization_mode="sync"),
}
res = {k: {"before": [], "after": []} for k in envs}
for r in range(6):
    for which in ("before", "after") if r % 2 == 0 else ("after", "before"):
        E.check_action = old_check if which == "before" else new_check
        for k, env in envs.items():
            env.reset(seed=r)
            rng = np.random.default_rng(r)
            acts = [rng.uniform(-1, 1, env.action_space.shape).astype(np.float32) for _ in range(16)]
            n = getattr(env, "num_envs", 1)
            steps = 0
            t = time.perf_counter()
            while time.perf_counter() - t < 1.0:
                out = env.step(acts[steps % 16])
                steps += 1
                if n == 1 and not hasattr(env, "num_envs") and (out[2] or out[3]):
                    env.reset()
            res[k][which].append(steps * n / (time.perf_counter() - t))
for k, v in res.items():
    b, a = statistics.median(v["before"]), statistics.median(v["after"])
    spread = f"{min(v['before']):,.0f}-{max(v['before']):,.0f} / {min(v['after']):,.0f}-{max(v['after']):,.0f}"
    print(f"{k}: before {b:,.0f}, after {a:,.0f} env steps/s: {a / b:.2f}x (runs: {spread})")
