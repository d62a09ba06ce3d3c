"""One episode on each of a batch of galleries, in one native batch per planner: the metric rows
the evaluations tabulate and the trajectories their figures draw."""

from __future__ import annotations

import inspect
import math
from typing import Any

import numpy as np


def run_batch(
    make_policy,
    env_kwargs: dict[str, Any],
    first_seed: int,
    n: int,
    record: int = 0,
    galleries: list[tuple[Any, int]] | None = None,
) -> tuple[list[dict], list[dict]]:
    """One episode on each of the galleries seeded ``first_seed .. first_seed + n - 1``, all in
    one native batch driven by ``make_policy(env)``; or, with ``galleries``, env i's episode on
    gallery ``galleries[i][0]`` seeded ``galleries[i][1]`` (e.g. the whole suite in one batch).
    Returns per-episode metric rows and, for the first ``record`` galleries, their trajectories
    (positions and joint angles at every step, the course, the formation's disc radius, links
    and least joint angle, and the outcome)."""
    from ..sb3 import GallerySB3VecEnv

    env = GallerySB3VecEnv(n, fixed_seed=None if galleries else first_seed, **env_kwargs)
    policy = make_policy(env)
    obs = env.reset()
    seeds = list(range(first_seed, first_seed + n))
    if galleries:
        if len(galleries) != n:
            raise ValueError(f"galleries has {len(galleries)} entries, expected n={n}")
        for i, (gallery, seed) in enumerate(galleries):
            env.batch.reset_one(i, gallery, seed)
        obs, seeds = env.batch.obs.copy(), [seed for _, seed in galleries]
    done = np.zeros(n, bool)
    # Coverage is weighted by progress: the mean width per metre travelled (swept area / distance).
    cov_sum, dist, track_max, steps = np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n)
    progress = env.last_info["progress"].copy()
    clear_min = env.last_info["min_clearance"].copy()
    collided = np.zeros(n, bool)
    change = np.zeros(n)
    prev = np.zeros((n, env.action_space.shape[0]), np.float32)
    rows: list[dict] = [{} for _ in range(n)]
    # No planner reaches the exit sooner: the shortest way from start to exit (a lower bound on
    # it, src/world/bound.rs) at the reference's top speed, which the env limits as a vector.
    v_max = env.config["limits"]["max_speed_mps"]
    bound = [c["shortest_way_m"] / v_max for c in map(env.course, range(n))]
    cfg = env.config  # what a figure needs to draw the formation: disc radius, links, joint range
    shape = {
        "radius_m": cfg["agents"]["radius_m"],
        "links": [link["agents"] for link in cfg["linkage"]["links"]],
        "theta_min_deg": cfg["limits"]["theta_min_deg"],
    }
    traj = [{"positions": [], "theta": [], "course": env.course(i), **shape} for i in range(min(record, n))]
    for i, t in enumerate(traj):
        st = env.state(i)
        t["positions"].append(st["positions"])
        t["theta"].append(st["theta"])
    # A planner need not plan the episodes that follow the counted ones (the oracle's search).
    rows_only = "active" in inspect.signature(policy.predict).parameters
    while not done.all():
        act, _ = policy.predict(obs, deterministic=True, **({"active": ~done} if rows_only else {}))
        act = np.clip(np.asarray(act, np.float32), -1, 1)
        obs, _, dones, infos = env.step(act)
        live = ~done
        last = env.last_info
        # For envs that just ended, the final step's values are in infos; last_info is the reset.
        now = {}
        for key in ("coverage", "tracking_error", "min_clearance", "progress", "collisions"):
            now[key] = last[key].copy()
            for i in np.flatnonzero(dones & live):
                now[key][i] = infos[i][key]
        ds = np.maximum(now["progress"] - progress, 0.0)
        progress = np.where(dones, last["progress"], now["progress"])
        cov_sum[live] += (now["coverage"] * ds)[live]
        dist[live] += ds[live]
        track_max[live] = np.maximum(track_max[live], now["tracking_error"][live])
        clear_min[live] = np.minimum(clear_min[live], now["min_clearance"][live])
        collided[live] |= now["collisions"][live] > 0
        change[live] += ((act - prev) ** 2).mean(axis=1)[live]
        prev = act
        steps[live] += 1
        for i, t in enumerate(traj):
            if live[i] and not dones[i]:  # an ended env already shows its next episode
                st = env.state(i)
                t["positions"].append(st["positions"])
                t["theta"].append(st["theta"])
        for i in np.flatnonzero(dones & live):
            inf = infos[i]
            rows[i] = {
                "seed": seeds[i],
                "success": float(inf["success"]),
                "time_to_exit_s": inf["time"] if inf["success"] else math.nan,
                "bound_s": bound[i],
                "coverage_m": cov_sum[i] / max(dist[i], 1e-12),
                "min_clearance_m": clear_min[i],
                "collisions": float(collided[i]),
                "tracking_error_m": track_max[i],
                "bits_broadcast": inf["bits_broadcast"],
                "action_change": change[i] / steps[i],
            }
        done |= dones
    for t, r in zip(traj, rows):
        t["positions"], t["theta"] = np.array(t["positions"]), np.array(t["theta"])
        t.update(success=r["success"], collided=r["collisions"], time_to_exit_s=r["time_to_exit_s"])
    return rows, traj
