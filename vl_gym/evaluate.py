"""Evaluate a learned policy against the analytic planners (``vl-gym evaluate``, ``training/evaluate.py``).

    vl-gym evaluate --model runs/<name>/model.zip [--n-galleries 100] [--difficulties 0,0.25,0.5,0.75,1]

The learned policy, PaperSchedule and GeometricPlanner each drive (a) the paper's gallery and
(b) the same N held-out random galleries at each difficulty (seeds from 2,000,000 up, disjoint
from training and from its periodic evaluation). Writes, next to the model unless ``--out``:
``report.md``, ``episodes.csv`` (one row per episode), ``summary.csv`` (mean and standard
deviation per planner and gallery set) and plots: ``trajectories.png`` (the three planners
through the same galleries, as the paper's Fig. 14), ``theta.png`` (their joint-angle
schedules) and ``success_vs_difficulty.png``.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Any

import numpy as np

from .baselines import GeometricPlanner, PaperSchedule
from .train import load_train_config

EVAL_SEED = 2_000_000
METRICS = [
    "success",
    "time_to_exit_s",
    "coverage_m",
    "min_clearance_m",
    "collisions",
    "tracking_error_m",
    "bits_broadcast",
    "action_change",
]


class LearnedPolicy:
    """A saved SB3 model with its observation normalisation: ``predict(raw_obs)``.

    ``config.json`` and ``vecnormalize.pkl`` are read from the model's directory, if there."""

    def __init__(self, model_path: str | Path, device: str = "cpu"):
        from stable_baselines3 import PPO, SAC
        from stable_baselines3.common.vec_env import VecNormalize

        from .sb3 import GallerySB3VecEnv

        path = Path(model_path)
        if not path.exists():
            raise ValueError(f"--model: {path} does not exist")
        cfg_path = path.parent / "config.json"
        self.train_config = load_train_config(cfg_path if cfg_path.exists() else None)
        self.model = {"ppo": PPO, "sac": SAC}[self.train_config.algo].load(str(path), device=device)
        norm = path.parent / "vecnormalize.pkl"
        self.vec_normalize = None
        if norm.exists():
            self.vec_normalize = VecNormalize.load(str(norm), GallerySB3VecEnv(1, **self.train_config.env))
            self.vec_normalize.training = False
            self.vec_normalize.norm_reward = False

    def predict(self, obs, state=None, episode_start=None, deterministic: bool = True):
        obs = np.asarray(obs, np.float32)
        if self.vec_normalize is not None:
            obs = self.vec_normalize.normalize_obs(obs)
        return self.model.predict(obs, deterministic=deterministic)


def run_batch(
    policy, env_kwargs: dict[str, Any], first_seed: int, n: int, record: int = 0
) -> tuple[list[dict], list[dict]]:
    """One episode on each of the galleries seeded ``first_seed .. first_seed + n - 1``, all in
    one native batch. Returns per-episode metric rows and, for the first ``record`` galleries,
    their trajectories (positions and joint angles at every step, and the course)."""
    from .sb3 import GallerySB3VecEnv

    env = GallerySB3VecEnv(n, fixed_seed=first_seed, **env_kwargs)
    obs = env.reset()
    seeds = list(range(first_seed, first_seed + n))
    done = np.zeros(n, bool)
    # Coverage is weighted by progress: the mean width per metre travelled (swept area / distance).
    cov_sum, dist, track_max, steps = np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n)
    progress = env.last_info["progress"].copy()
    clear_min = env.last_info["min_clearance"].copy()
    collided = np.zeros(n, bool)
    change = np.zeros(n)
    prev = np.zeros((n, env.action_space.shape[0]), np.float32)
    rows: list[dict] = [{} for _ in range(n)]
    traj = [{"positions": [], "theta": [], "course": env.course(i)} for i in range(min(record, n))]
    for i, t in enumerate(traj):
        t["positions"].append(env._core.state(i)["positions"])
        t["theta"].append(env._core.state(i)["theta"])
    while not done.all():
        act, _ = policy.predict(obs, deterministic=True)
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
                st = env._core.state(i)
                t["positions"].append(st["positions"])
                t["theta"].append(st["theta"])
        for i in np.flatnonzero(dones & live):
            inf = infos[i]
            rows[i] = {
                "seed": seeds[i],
                "success": float(inf["success"]),
                "time_to_exit_s": inf["time"] if inf["success"] else math.nan,
                "coverage_m": cov_sum[i] / max(dist[i], 1e-12),
                "min_clearance_m": clear_min[i],
                "collisions": float(collided[i]),
                "tracking_error_m": track_max[i],
                "bits_broadcast": inf["bits_broadcast"],
                "action_change": change[i] / steps[i],
            }
        done |= dones
    for t in traj:
        t["positions"], t["theta"] = np.array(t["positions"]), np.array(t["theta"])
    return rows, traj


def _stats(rows: list[dict]) -> dict[str, tuple[float, float]]:
    out = {}
    for m in METRICS:
        v = np.array([r[m] for r in rows], float)
        v = v[np.isfinite(v)]
        out[m] = (float(v.mean()), float(v.std())) if len(v) else (math.nan, math.nan)
    return out


def evaluate(
    model: str | None,
    n_galleries: int = 100,
    difficulties=(0.0, 0.25, 0.5, 0.75, 1.0),
    out: Path | None = None,
    env_overrides: dict | None = None,
) -> Path:
    """Evaluate; return the path of ``report.md``."""
    from . import plots

    policies: dict[str, Any] = {}
    env_kwargs: dict[str, Any] = {}
    if model:
        learned = LearnedPolicy(model)
        policies["learned"] = learned
        env_kwargs = dict(learned.train_config.env)
        out = out or Path(model).parent
    out = Path(out or "evaluation")
    out.mkdir(parents=True, exist_ok=True)
    env_kwargs.update(env_overrides or {})
    env_kwargs.pop("difficulty", None)
    env_kwargs.pop("gallery", None)
    from .sb3 import GallerySB3VecEnv

    probe = GallerySB3VecEnv(1, **env_kwargs)
    policies["PaperSchedule"] = PaperSchedule(probe)
    policies["GeometricPlanner"] = GeometricPlanner(probe)
    sets = [("paper", {"gallery": "paper"}, 1)]
    sets += [(f"random d={d:g}", {"difficulty": d}, n_galleries) for d in difficulties]
    all_rows, table, trajs = [], {}, {}
    for set_name, kw, count in sets:
        for name, pol in policies.items():
            record = 1 if set_name == "paper" else 2 if kw.get("difficulty") == 0.5 else 0
            rows, traj = run_batch(pol, {**env_kwargs, **kw}, EVAL_SEED, count, record)
            for r in rows:
                r.update(planner=name, galleries=set_name)
            all_rows += rows
            table[(set_name, name)] = _stats(rows)
            if traj:
                trajs[(set_name, name)] = traj
            print(f"{set_name:<14} {name:<17} success {table[(set_name, name)]['success'][0]:.2f}", flush=True)
    with open(out / "episodes.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=["galleries", "planner", "seed", *METRICS])
        w.writeheader()
        w.writerows(all_rows)
    with open(out / "summary.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["galleries", "planner", *[f"{m}_{s}" for m in METRICS for s in ("mean", "std")]])
        for (g, p), st in table.items():
            w.writerow([g, p, *[v for m in METRICS for v in st[m]]])
    figs = plots.save_evaluation_figures(table, trajs, list(policies), difficulties, out)
    lines = ["# Evaluation: learned policy vs the analytic planners", ""]
    if model:
        lines += [f"Model: `{model}`", ""]
    lines += [
        f"Random galleries: {n_galleries} per difficulty, seeds {EVAL_SEED}..{EVAL_SEED + n_galleries - 1} "
        "(disjoint from training). Values are mean ± standard deviation over episodes; time to exit "
        "over successful episodes only; clearances are read up to 0.2 m minus the agent radius "
        "(0.17 m by default), so a larger smallest clearance shows as that.",
        "",
    ]
    head = ["galleries", "planner", *METRICS]
    lines += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for (g, p), st in table.items():
        cells = [f"{st[m][0]:.3g} ± {st[m][1]:.2g}" for m in METRICS]
        lines.append(f"| {g} | {p} | " + " | ".join(cells) + " |")
    lines += [""] + [f"![{f.stem}]({f.name})" for f in figs] + [""]
    report = out / "report.md"
    report.write_text("\n".join(lines))
    print(f"wrote {report}")
    return report
