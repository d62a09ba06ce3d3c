"""Evaluate a learned policy against the analytic planners (``vl-gym evaluate``, ``training/evaluate.py``).

    vl-gym evaluate --model runs/<name>/model.zip [--n-galleries 25] [--difficulties 0,0.5,1]
                    [--adversarial N] [--json FILE]

Five planners -- ``learned`` (the model), ``paper`` (PaperSchedule, Eqs. 13-15), ``geometric``
(GeometricPlanner), ``centreline`` (CentreLinePlanner, a heuristic that sees the whole gallery)
and ``oracle`` (OraclePlanner, the search over the formation's configurations) -- each drive
(a) the 32 hand-designed galleries of the suite (``configs/galleries/``, never trained on),
(b) held-out random galleries stratified by family and difficulty (``--n-galleries`` per
family and difficulty, 5 x 3 x 25 = 375 by default; seeds from 2,000,000 up, disjoint from
training and from its periodic evaluation), (c) the paper's gallery and, with
``--adversarial N``, (d) N certified mutants of the suite's and random galleries and the
galleries climbed against the policy (:mod:`vl_gym.lab.adversarial`). Writes, next to the
model unless ``--out``: ``report.md`` (success with a 95 % Wilson interval, time to exit,
coverage across the corridor, clearance; a table per suite gallery and per stratum),
``episodes.csv`` (one row per episode), ``summary.csv`` (mean and standard deviation per
planner and gallery set), ``evaluation.json`` (also ``--json FILE``) and plots:
``suite.png`` (every planner's path through every suite gallery), ``suite_footprints*.png``
(each planner's formation every 0.75 m, coloured by joint angle), ``success_by_family.png``,
``trajectories.png`` and ``theta.png`` (the paper's gallery, as its Fig. 14) and, with
``--adversarial``, ``adversarial_*.png`` (the worst mutants, every planner's footprints) and
``adversarial_galleries.json``.
"""

from __future__ import annotations

import csv
import json
import math
import time
from pathlib import Path
from typing import Any

import numpy as np

from ..baselines import CentreLinePlanner, GeometricPlanner, OraclePlanner, PaperSchedule
from ..config import DEFAULT_RUN, FAMILIES, QUERY_REACH_M, build_env_config, config_error, missing_path, suite_galleries
from ..policy import TrainedPolicy, pretrained_dir
from .rollout import run_batch
from .seeds import describe
from .train import load_model
from .train_config import load_train_config

# Galleries here are seeded from EVAL_SEED up, far below STREAM_BASE (2**62), the least seed of any
# training or periodic-evaluation stream (vl_gym.lab.seeds): never one of those, whatever the run's seed.
EVAL_SEED = 2_000_000
PLANNERS = {
    "paper": PaperSchedule,
    "geometric": GeometricPlanner,
    "centreline": CentreLinePlanner,
    "oracle": OraclePlanner,
}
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


def model_file(model: str | Path) -> Path:
    """``model`` as a path: ``pretrained`` (or ``pretrained:NAME``) is a shipped policy's ``model.zip``."""
    if str(model) == "pretrained" or str(model).startswith("pretrained:"):
        return pretrained_dir(str(model).partition(":")[2] or DEFAULT_RUN) / "model.zip"
    return Path(model)


class LearnedPolicy(TrainedPolicy):
    """A saved SB3 model with its observation normalisation: ``predict(raw_obs)``; ``env_config``,
    the env it was trained for, and ``make_env(**overrides)``, that env built.

    ``config.json`` and ``vecnormalize.pkl`` are read from the model's directory, if there;
    ``pretrained`` names the shipped policy (:func:`model_file`)."""

    def __init__(self, model_path: str | Path, device: str = "cpu"):
        from stable_baselines3.common.vec_env import VecNormalize

        from ..sb3 import GallerySB3VecEnv

        path = model_file(model_path)
        if not path.is_file():
            raise missing_path("--model", path)
        cfg_path = path.parent / "config.json"
        self.train_config = load_train_config(cfg_path if cfg_path.exists() else None)
        self.model = load_model(self.train_config.algo, path, "--model", device=device)
        self.env_config = build_env_config(**self.train_config.env)
        self.observation_dim = int(np.prod(self.model.observation_space.shape))
        norm = path.parent / "vecnormalize.pkl"
        self.vec_normalize = None
        if norm.exists():
            self.vec_normalize = VecNormalize.load(str(norm), GallerySB3VecEnv(1, **self.train_config.env))
            self.vec_normalize.training = False
            self.vec_normalize.norm_reward = False

    def predict(self, obs, state=None, episode_start=None, deterministic: bool = True):
        """SB3's ``predict`` on the normalised ``obs`` (one observation or a batch); an observation of
        another env's size is a ``ValueError`` saying which env this policy needs."""
        obs = self.check_observation(obs)
        if self.vec_normalize is not None:
            obs = self.vec_normalize.normalize_obs(obs)
        return self.model.predict(obs, deterministic=deterministic)


def nominal(env_config: dict[str, Any]) -> dict[str, Any]:
    """``env_config`` as the evaluations fly it: without its galleries, disturbances and their
    randomisation (`vl-gym robustness` measures those)."""
    return {k: v for k, v in env_config.items() if k not in ("difficulty", "gallery", "disturbances", "randomize")}


def suite_successes(policy, env_config: dict[str, Any]) -> dict[str, bool]:
    """Whether ``policy`` passes each suite gallery flying ``env_config`` nominally (its gallery,
    disturbances and randomisation left out), each episode as :func:`evaluate` flies it."""
    env = nominal(env_config)
    names = list(suite_galleries())
    galleries = [(f"suite:{n}", EVAL_SEED) for n in names]
    rows, _ = run_batch(lambda _env: policy, {"config": env}, EVAL_SEED, len(names), galleries=galleries)
    return {n: bool(r["success"]) for n, r in zip(names, rows)}


def wilson(successes: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """The Wilson score interval of a success rate (``successes`` of ``n``), at ``confidence``
    (scipy's ``binomtest(...).proportion_ci(method="wilson")``); nan for no trials."""
    from scipy.stats import binomtest

    if n == 0:
        return (math.nan, math.nan)
    ci = binomtest(int(successes), int(n)).proportion_ci(confidence_level=confidence, method="wilson")
    return (float(ci.low), float(ci.high))


def t_interval(values: list[float], confidence: float = 0.95) -> tuple[float, float, float]:
    """Mean and its Student-t interval at ``confidence`` over independent runs (e.g. training
    seeds), for any number n of them (the quantile of n - 1 degrees of freedom, from scipy); the
    interval is nan for a single run."""
    from scipy.stats import t

    n, m = len(values), sum(values) / len(values)
    if n < 2:
        return (m, math.nan, math.nan)
    sd = math.sqrt(sum((x - m) ** 2 for x in values) / (n - 1))
    half = float(t.ppf(0.5 + confidence / 2, n - 1)) * sd / math.sqrt(n)
    return (m, m - half, m + half)


def _stats(rows: list[dict]) -> dict[str, tuple[float, float]]:
    out = {}
    for m in METRICS:
        v = np.array([r[m] for r in rows], float)
        v = v[np.isfinite(v)]
        out[m] = (float(v.mean()), float(v.std())) if len(v) else (math.nan, math.nan)
    return out


def check_settings(n_galleries, difficulties, suite=None, adversarial=0, name=lambda setting: setting) -> None:
    """``ConfigError`` naming the setting (as ``name`` spells it) unless ``n_galleries`` is a positive
    integer, ``difficulties`` a non-empty list of numbers in [0, 1] and ``suite`` ``None`` or a list
    of suite gallery names."""
    if isinstance(n_galleries, bool) or not isinstance(n_galleries, int) or n_galleries < 1:
        raise config_error(name("n_galleries"), f"must be a positive integer, got {n_galleries!r}")
    if not (
        isinstance(difficulties, (list, tuple))
        and difficulties
        and all(isinstance(d, (int, float)) and not isinstance(d, bool) and 0 <= d <= 1 for d in difficulties)
    ):
        raise config_error(name("difficulties"), f"must be numbers, each in [0, 1], got {difficulties!r}")
    if suite is not None:
        known = suite_galleries()
        if not (isinstance(suite, (list, tuple)) and all(g in known for g in map(str, suite))):
            raise config_error(name("suite"), f"must be a list of suite gallery names {sorted(known)}, got {suite!r}")
    if isinstance(adversarial, bool) or not isinstance(adversarial, int) or not 0 <= adversarial <= 100_000:
        raise config_error(name("adversarial"), f"must be an integer in [0, 100000], got {adversarial!r}")


def _sets(n_galleries: int, difficulties, suite) -> list[tuple[str, str, dict, int, int]]:
    """(set, gallery label, env kwargs, first seed, count) of every batch of the evaluation."""
    out = [("suite", name, {"gallery": f"suite:{name}"}, EVAL_SEED, 1) for name in suite]
    for i, fam in enumerate(FAMILIES):
        for j, d in enumerate(difficulties):
            families = {f: float(f == fam) for f in FAMILIES}
            kw = {"gallery": {"kind": "random", "difficulty": d, "families": families}}
            out.append(("random", f"{fam} d={d:g}", kw, EVAL_SEED + 10_000 * (i * len(difficulties) + j), n_galleries))
    out.append(("paper", "paper", {"gallery": "paper"}, EVAL_SEED, 1))
    return out


def _summary(rows: list[dict]) -> dict[str, Any]:
    k, n = int(sum(r["success"] for r in rows)), len(rows)
    st = _stats(rows)
    return {
        "success": k / max(n, 1),
        "ci95": wilson(k, n),
        "n": n,
        **{m: st[m][0] for m in ("time_to_exit_s", "coverage_m", "min_clearance_m", "collisions")},
    }


def evaluate(
    model: str | None,
    n_galleries: int = 25,
    difficulties=(0.0, 0.5, 1.0),
    out: Path | None = None,
    env_overrides: dict | None = None,
    suite: list[str] | None = None,
    json_path: Path | None = None,
    adversarial: int = 0,
    progress: bool | None = None,
) -> Path:
    """Evaluate (see the module docstring); return the path of ``report.md``. ``suite`` limits
    the suite galleries (default: all); ``adversarial`` adds that many certified mutants and the
    galleries climbed against the policy (:mod:`vl_gym.lab.adversarial`). ``progress``: bars of
    the planners flown and of the mutants' certification and climb (:mod:`vl_gym.lab.progress`)."""
    from . import plots
    from .progress import bar

    check_settings(n_galleries, difficulties, suite, adversarial)
    makers: dict[str, Any] = {}
    env_kwargs: dict[str, Any] = {}
    if model:
        learned = LearnedPolicy(model)
        makers["learned"] = lambda env: learned
        env_kwargs = learned.train_config.env
        # A shipped policy's report goes to runs/, not into the installed package.
        shipped = model_file(model) != Path(model)
        out = out or (Path("runs") / str(model).replace(":", "_") if shipped else Path(model).parent)
    out = Path(out or "evaluation")
    out.mkdir(parents=True, exist_ok=True)
    # Nominal: the galleries are the evaluation's.
    env_kwargs = nominal(env_kwargs)
    env_kwargs.update(env_overrides or {})
    makers.update(PLANNERS)
    names = list(suite_galleries()) if suite is None else list(suite)
    rows_by: dict[tuple[str, str, str], list[dict]] = {}
    trajs: dict[tuple[str, str], dict] = {}
    sets = _sets(n_galleries, difficulties, names)
    # Every episode of every set in one batch per planner: env i flies gallery i with its seed.
    # The suite's and the paper's come first, as their trajectories are drawn.
    sets.sort(key=lambda st: st[0] == "random")
    episodes = [(kw["gallery"], seed + k) for _, _, kw, seed, count in sets for k in range(count)]
    drawn = sum(count for name, *_, count in sets if name != "random")
    shown = bar(len(makers), f"evaluate ({len(episodes)} episodes each)", progress, unit="planner")
    for planner, make in makers.items():
        t0 = time.perf_counter()
        shown.set_postfix_str(planner)
        rows, traj = run_batch(make, env_kwargs, EVAL_SEED, len(episodes), record=drawn, galleries=episodes)
        shown.update(1)
        at = 0
        for set_name, label, _, _, count in sets:
            for r in rows[at : at + count]:
                r.update(planner=planner, set=set_name, gallery=label)
            rows_by[(set_name, label, planner)] = rows[at : at + count]
            if at < drawn:
                trajs[(label, planner)] = traj[at]
            at += count
        print(f"{planner}: {len(episodes)} episodes in {time.perf_counter() - t0:.0f} s", flush=True)
    shown.close()
    for set_name, label, *_ in sets:
        if set_name != "suite":
            line = ", ".join(
                f"{p} {np.mean([r['success'] for r in rows_by[(set_name, label, p)]]):.2f}" for p in makers
            )
            print(f"{label:<14} success: {line}", flush=True)
    all_rows = [r for st in _sets(n_galleries, difficulties, names) for p in makers for r in rows_by[(st[0], st[1], p)]]
    planners = list(makers)
    by_set = {
        s: {p: _summary([r for r in all_rows if r["set"] == s and r["planner"] == p]) for p in planners}
        for s in ("suite", "random", "paper")
    }
    strata = [label for s, label, *_ in _sets(n_galleries, difficulties, []) if s == "random"]
    by_stratum = {p: {g: _summary(rows_by[("random", g, p)]) for g in strata} for p in planners}
    by_family = {
        p: {
            f: _summary([r for g in strata if g.startswith(f + " ") for r in rows_by[("random", g, p)]])
            for f in FAMILIES
        }
        for p in planners
    }
    # Time to the exit against GeometricPlanner's, on the galleries both pass.
    key = lambda r: (r["set"], r["gallery"], r["seed"])  # noqa: E731
    geo = {key(r): r["time_to_exit_s"] for r in all_rows if r["planner"] == "geometric" and r["success"]}
    time_ratio = {}
    for p in planners:
        both = [
            (r["time_to_exit_s"], geo[key(r)]) for r in all_rows if r["planner"] == p and r["success"] and key(r) in geo
        ]
        time_ratio[p] = float(np.mean([a / b for a, b in both])) if both else math.nan
    bound_ratio = {
        p: float(np.mean([r["time_to_exit_s"] / r["bound_s"] for r in all_rows if r["planner"] == p and r["success"]]))
        for p in planners
    }
    result = {
        "suite": {p: by_set["suite"][p]["success"] for p in planners},
        "random": {p: by_set["random"][p]["success"] for p in planners},
        "paper": {p: by_set["paper"][p] for p in planners},
        "ci95": {s: {p: by_set[s][p]["ci95"] for p in planners} for s in ("suite", "random")},
        "random_by_family": {p: {f: by_family[p][f]["success"] for f in FAMILIES} for p in planners},
        "suite_by_gallery": {p: {g: rows_by[("suite", g, p)][0]["success"] for g in names} for p in planners},
        "time_to_exit_vs_geometric": time_ratio,
        "time_to_exit_vs_bound": bound_ratio,
        "n_random": by_set["random"][planners[0]]["n"],
        "env": env_kwargs,
    }
    adv = None
    if adversarial:
        from .adversarial import evaluate_adversarial

        adv, _, adv_figs = evaluate_adversarial(
            makers, env_kwargs, names, adversarial, out, episode_seed=EVAL_SEED, progress=progress
        )
        for set_name, by_planner in adv["rows"].items():
            summaries = {p: _summary(rs) for p, rs in by_planner.items()}
            result[set_name] = {p: b["success"] for p, b in summaries.items()}
            result["ci95"][set_name] = {p: b["ci95"] for p, b in summaries.items()}
            by_set[set_name] = summaries
            for p, rs in by_planner.items():
                all_rows += [
                    {**r, "planner": p, "set": set_name, "gallery": f"{set_name} {i}"} for i, r in enumerate(rs)
                ]
        result["adversarial_tried"], result["adversarial_target"] = adv["tried"], adv["target"]
    for path in {out / "evaluation.json", *([Path(json_path)] if json_path else [])}:
        Path(path).write_text(json.dumps(result, indent=2))
    _write_tables(out, all_rows, rows_by, planners)
    figs = plots.save_evaluation_figures(trajs, by_family, names, planners, out) + (adv_figs if adv else [])
    report = out / "report.md"
    report.write_text(_report(model, result, by_set, by_stratum, rows_by, names, planners, n_galleries, figs))
    print(f"wrote {report}")
    return report


def _write_tables(out: Path, all_rows: list[dict], rows_by: dict, planners: list[str]) -> None:
    with open(out / "episodes.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=["set", "gallery", "planner", "seed", *METRICS, "bound_s"])
        w.writeheader()
        w.writerows(all_rows)
    with open(out / "summary.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["galleries", "planner", *[f"{m}_{s}" for m in METRICS for s in ("mean", "std")]])
        for s in ("suite", "random", "paper"):
            for p in planners:
                st = _stats([r for r in all_rows if r["set"] == s and r["planner"] == p])
                w.writerow([s, p, *[v for m in METRICS for v in st[m]]])
        for (s, g, p), rows in rows_by.items():
            if s == "random":
                st = _stats(rows)
                w.writerow([f"random/{g}", p, *[v for m in METRICS for v in st[m]]])


def _cell(r: dict) -> str:
    if r["success"]:
        return f"{r['time_to_exit_s']:.1f} s"
    return "collision" if r["collisions"] else "time out"


def _report(model, result, by_set, by_stratum, rows_by, names, planners, n_galleries, figs) -> str:
    lines = ["# Evaluation: learned policy vs the analytic planners", ""]
    if model:
        lines += [f"Model: `{model}`", ""]
    if result["env"]:
        lines += [f"Env config over the defaults, for every planner (the policy's, as trained): `{result['env']}`", ""]
    lines += [
        f"Suite: the {len(names)} hand-designed galleries of `configs/galleries/` (never trained on). Random: "
        f"{result['n_random']} held-out galleries, {n_galleries} per family and difficulty (seeds from {EVAL_SEED}, "
        f"below 2^62; training galleries: {describe('seed', 'num_envs')}; disjoint). "
        "Success with its 95 % Wilson interval; time to exit over successful episodes; "
        "coverage is the formation's width across the centre line, weighted by progress; clearances are read up "
        f"to {QUERY_REACH_M:g} m minus the agent radius.",
        "",
    ]
    if "adversarial" in by_set:
        climbed = by_set["climbed"][planners[0]]["n"] if "climbed" in by_set else 0
        lines += [
            f"Adversarial: {by_set['adversarial'][planners[0]]['n']} mutants of the suite's and random galleries "
            f"(seeds of the 'adversarial' streams, disjoint from training's) that the certificate passes with at least "
            f"2 cm ({result['adversarial_tried']} tried); climbed: {climbed} of them "
            f"mutated further against {result['adversarial_target']} ({len(planners)} planners fly them; "
            "the galleries are in `adversarial_galleries.json`).",
            "",
        ]
    lines += [
        "| galleries | planner | success [95 % CI] | time to exit (s) | coverage (m) | min clearance (m) "
        "| collisions |",
        "|---|---|---|---|---|---|---|",
    ]
    for s in by_set:
        for p in planners:
            b = by_set[s][p]
            lo, hi = b["ci95"]
            lines.append(
                f"| {s} | {p} | {b['success']:.3f} [{lo:.2f}, {hi:.2f}] | {b['time_to_exit_s']:.1f} | "
                f"{b['coverage_m']:.3f} | {b['min_clearance_m']:.3f} | {b['collisions']:.2f} |"
            )
    ratio = ", ".join(f"{p} {v:.2f}" for p, v in result["time_to_exit_vs_geometric"].items())
    bound = ", ".join(f"{p} {v:.2f}" for p, v in result["time_to_exit_vs_bound"].items())
    lines += [
        "",
        f"Time to exit relative to GeometricPlanner's, on the galleries both pass: {ratio}.",
        "",
        "Time to exit relative to the time bound (a lower bound on the shortest way from start to exit over "
        "`limits.max_speed_mps`, the reference's top speed as a vector: no planner can beat it), over each "
        f"planner's successes: {bound}.",
        "",
    ]
    lines += [
        "## Suite, per gallery",
        "",
        "| gallery | " + " | ".join(planners) + " |",
        "|---" * (1 + len(planners)) + "|",
    ]
    for g in names:
        lines.append(f"| {g} | " + " | ".join(_cell(rows_by[("suite", g, p)][0]) for p in planners) + " |")
    lines += ["", "## Random galleries, per family and difficulty (success)", ""]
    lines += ["| stratum | " + " | ".join(planners) + " |", "|---" * (1 + len(planners)) + "|"]
    for g in by_stratum[planners[0]]:
        lines.append(f"| {g} | " + " | ".join(f"{by_stratum[p][g]['success']:.2f}" for p in planners) + " |")
    lines += [""] + [f"![{f.stem}]({f.name})" for f in figs] + [""]
    return "\n".join(lines)
