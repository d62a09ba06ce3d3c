"""The robustness study: the paper's scenarios and the gallery suite under each fault class at
three severities (``vl-gym robustness``).

- **Scenarios** (paper §4.4's comparison, now under disturbance): the gallery flown by the
  virtual linkage and by the virtual structure, a few seeds each. Per run: the formation error
  (the planner's commanded shape fitted rigidly onto the agents, its largest residual, m), the tracking
  error (agent to placeholder, m), both as their largest value after the first 2 s, collisions
  and the smallest clearance.
- **Gallery suite**: GeometricPlanner, the oracle and (with ``--model``, one or more training
  seeds of one config) the learned policy on the hand-designed galleries, and every planner
  with PaperSchedule on the paper's gallery. Per condition: success (with a 95 % Wilson
  interval; for several seeds each seed, their mean and its Student-t interval), collisions,
  clearance, tracking error; and, per fault class at the middle severity, the learned
  policy's loss of success against nominal and its margin over GeometricPlanner.

Writes ``robustness.json``, ``report.md`` and the figures into the output folder.
"""

from __future__ import annotations

import json
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..config import config_error, suite_galleries
from ..scenarios import load_scenario, run_scenario
from .evaluate import EVAL_SEED, PLANNERS, LearnedPolicy, t_interval, wilson
from .rollout import run_batch

SEVERITIES = ("low", "mid", "high")
FAULTS: dict[str, list[dict[str, Any]]] = {
    "velocity_noise": [{"velocity_noise_mps": v} for v in (0.01, 0.03, 0.05)],
    "localisation_noise": [{"localisation_noise_m": v} for v in (0.005, 0.01, 0.02)],
    "drift": [{"drift_mps": [0.0, v]} for v in (0.02, 0.05, 0.1)],
    "limits": [{"speed_limit_mps": v, "accel_limit_mps2": a} for v, a in ((0.5, 5.0), (0.3, 2.0), (0.2, 1.0))],
    # Agents lost to their link servers: 1, then 7, then 3 (not a tip, not the joint).
    "lost_agents": [
        {"failures": [{"agent": a, "time_s": 2.0, "mode": "lost"} for a in (1, 7, 3)[:k]]} for k in (1, 2, 3)
    ],
    "dropouts": [{"dropout_prob": p, "dropout_s": 0.5} for p in (0.005, 0.02, 0.05)],
    "broadcast_loss": [{"broadcast_loss_prob": p} for p in (0.1, 0.3, 0.6)],
    "broadcast_delay": [{"broadcast_delay_s": d} for d in (0.1, 0.3, 0.6)],
}
"""Each fault class's disturbances at the low, mid and high severity (units in the keys)."""

SCENARIOS = {"linkage": "gallery_2link", "virtual_structure": "gallery_virtual_structure"}
SETTLE_S = 2.0


def conditions() -> list[tuple[str, str, dict[str, Any]]]:
    """(fault class, severity, disturbances) of every condition, the nominal one first."""
    out = [("none", "-", {})]
    for fault, levels in FAULTS.items():
        out += [(fault, sev, d) for sev, d in zip(SEVERITIES, levels)]
    return out


def scenario_rows(seeds: int, progress: bool | None = None) -> list[dict[str, Any]]:
    """The scenario runs of every condition, linkage and virtual structure, ``seeds`` each
    (``progress``: a bar of the runs, see :mod:`vl_gym.lab.progress`)."""
    from .progress import bar

    rows = []
    runs = len(SCENARIOS) * sum(seeds if d else 1 for *_, d in conditions())
    shown = bar(runs, "robustness scenarios", progress, unit="run")
    for method, name in SCENARIOS.items():
        base = load_scenario(name)
        for fault, sev, d in conditions():
            for seed in range(seeds if d else 1):
                tr = run_scenario({**base, "disturbances": d, "seed": seed})
                shown.update(1)
                after = tr.t >= SETTLE_S
                m = tr.metrics
                rows.append(
                    {
                        "method": method,
                        "fault": fault,
                        "severity": sev,
                        "seed": seed,
                        "formation_error_m": float(tr.formation_error[after].max()),
                        "tracking_error_m": float(tr.tracking_max[after].max()),
                        "collisions": int(m["wall_collisions"] + m["agent_collisions"]),
                        "min_clearance_m": float(m["min_clearance_m"]),
                    }
                )
    shown.close()
    return rows


def suite_rows(
    makers: dict[str, Any], env_kwargs: dict[str, Any], galleries: list[str], seeds: int, progress: bool | None = None
) -> list[dict]:
    """Episode rows of every planner, condition and gallery (``seeds`` episodes each, their
    disturbances drawn from different seeds); PaperSchedule on the paper's gallery only.
    ``progress``: a bar of the conditions (see :mod:`vl_gym.lab.progress`)."""
    from .progress import bar

    rows = []
    shown = bar(len(conditions()), "robustness suite", progress, unit="condition")
    for fault, sev, d in conditions():
        t0 = time.perf_counter()
        shown.set_postfix_str(f"{fault} {sev}")
        for planner, make in makers.items():
            for g in ["paper"] if planner == "paper" else [*galleries, "paper"]:
                gallery = "paper" if g == "paper" else f"suite:{g}"
                kw = {**env_kwargs, "gallery": gallery, "disturbances": d}
                batch, _ = run_batch(make, kw, EVAL_SEED, seeds if d else 1)
                rows += [{**r, "planner": planner, "gallery": g, "fault": fault, "severity": sev} for r in batch]
        done = [r for r in rows if r["fault"] == fault and r["severity"] == sev and r["gallery"] != "paper"]
        line = ", ".join(
            f"{p} {np.mean([r['success'] for r in done if r['planner'] == p]):.2f}" for p in makers if p != "paper"
        )
        shown.update(1)
        print(f"{fault:>18} {sev:<4} suite success: {line}  ({time.perf_counter() - t0:.0f} s)", flush=True)
    shown.close()
    return rows


def _table(rows: list[dict], key: str, groups: list[str], value: str, agg) -> dict[str, dict[str, float]]:
    """``{group: {"fault/severity": agg(values)}}`` over ``rows``."""
    out: dict[str, dict[str, float]] = {}
    for g in groups:
        out[g] = {}
        for fault, sev, _ in conditions():
            vals = [r[value] for r in rows if r[key] == g and r["fault"] == fault and r["severity"] == sev]
            if vals:
                out[g][f"{fault}/{sev}"] = float(agg(vals))
    return out


def study(
    models: Sequence[str] = (),
    out: Path = Path("robustness"),
    galleries: list[str] | None = None,
    seeds: int = 2,
    scenario_seeds: int = 3,
    follow: bool = True,
    progress: bool | None = None,
) -> Path:
    """Runs the study (see the module docstring); returns the report's path. ``follow=False``
    runs GeometricPlanner and the oracle without slowing for agents that trail their
    placeholders (see :mod:`vl_gym.baselines`); ``progress``: bars (:mod:`vl_gym.lab.progress`)."""
    from . import plots

    names = list(suite_galleries()) if galleries is None else list(galleries)
    unknown = sorted(set(names) - set(suite_galleries()))
    if unknown:
        raise config_error("--galleries", f"{unknown} are not suite galleries; see vl_gym.suite_galleries()")
    for option, n in (("--seeds", seeds), ("--scenario-seeds", scenario_seeds)):
        if n < 1:
            raise config_error(option, f"must be >= 1, got {n}")
    makers: dict[str, Any] = {
        "paper": PLANNERS["paper"],
        "geometric": lambda env: PLANNERS["geometric"](env, follow=follow),
        "oracle": lambda env: PLANNERS["oracle"](env, follow=follow),
    }
    env_kwargs: dict[str, Any] = {}
    seeds_of = [f"learned[{i}]" for i in range(len(models))]
    if models:
        policies = [LearnedPolicy(m) for m in models]
        # The policies' env (their sensing), with the study's galleries and disturbances.
        drop = ("gallery", "difficulty", "disturbances", "randomize")
        envs = [{k: v for k, v in p.train_config.env.items() if k not in drop} for p in policies]
        if any(e != envs[0] for e in envs):
            raise config_error(
                "--model", "the models were trained with different env configs; pass seeds of one config"
            )
        env_kwargs = envs[0]
        for name, policy in zip(seeds_of, policies):
            makers[name] = lambda env, p=policy: p
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    sc = scenario_rows(scenario_seeds, progress)
    print(f"scenarios: {len(sc)} runs in {time.perf_counter() - t0:.0f} s", flush=True)
    ep = suite_rows(makers, env_kwargs, names, seeds, progress)
    suite = [r for r in ep if r["gallery"] != "paper"]
    planners = [p for p in makers if p != "paper"]
    success = _table(suite, "planner", planners, "success", np.mean)
    if seeds_of:
        success["learned"] = {c: float(np.mean([success[p][c] for p in seeds_of])) for c in success[seeds_of[0]]}
    result = {
        "conditions": {f"{f}/{s}": d for f, s, d in conditions()},
        "scenario": {
            m: _table(sc, "method", list(SCENARIOS), m, np.max)
            for m in ("formation_error_m", "tracking_error_m", "collisions", "min_clearance_m")
        },
        "suite_success": success,
        "suite_ci95": {p: {c: _ci(suite, p, c) for c in success[p]} for p in planners},
        "learned_seeds": {"models": list(models), "mean_ci95": _seed_ci(success, seeds_of)},
        "targets_mid": _targets(success, seeds_of),
        "suite_collisions": _table(suite, "planner", planners, "collisions", np.mean),
        "suite_min_clearance_m": _table(suite, "planner", planners, "min_clearance_m", np.min),
        "suite_tracking_error_m": _table(suite, "planner", planners, "tracking_error_m", np.max),
        "suite_failures": _failures(suite, planners),
        "paper_gallery_success": _table(
            [r for r in ep if r["gallery"] == "paper"], "planner", list(makers), "success", np.mean
        ),
        "galleries": names,
        "seeds": seeds,
        "follow": follow,
        "env": env_kwargs,
    }
    (out / "robustness.json").write_text(json.dumps(result, indent=2))
    shown = {p: v for p, v in success.items() if p not in seeds_of}
    figs = plots.save_robustness_figures({**result, "suite_success": shown}, list(FAULTS), SEVERITIES, out)
    report = out / "report.md"
    report.write_text(_report(result, list(shown), figs, list(models)))
    print(f"wrote {report} ({time.perf_counter() - t0:.0f} s)")
    return report


def _ci(rows: list[dict], planner: str, condition: str) -> tuple[float, float]:
    """The Wilson 95 % interval of ``planner``'s success under ``condition`` ("fault/severity")."""
    fault, sev = condition.split("/")
    ok = [r["success"] for r in rows if r["planner"] == planner and r["fault"] == fault and r["severity"] == sev]
    return wilson(int(sum(ok)), len(ok))


def _failures(rows: list[dict], planners: list[str]) -> dict[str, dict[str, list[str]]]:
    """``{planner: {"fault/severity": ["gallery (disturbance seed)", ...]}}`` of the failed
    suite episodes, conditions without one left out."""
    out: dict[str, dict[str, list[str]]] = {p: {} for p in planners}
    for r in rows:
        if r["planner"] in out and not r["success"]:
            cond = f"{r['fault']}/{r['severity']}"
            out[r["planner"]].setdefault(cond, []).append(f"{r['gallery']} ({r['seed'] - EVAL_SEED})")
    return out


def _seed_ci(success: dict, seeds_of: list[str]) -> dict[str, tuple[float, float, float]]:
    """Per condition: the learned policy's mean success over its seeds and its 95 % interval."""
    if not seeds_of:
        return {}
    return {c: t_interval([success[p][c] for p in seeds_of]) for c in success[seeds_of[0]]}


def _targets(success: dict, seeds_of: list[str]) -> dict[str, dict[str, float]]:
    """Per fault class at the middle severity: the learned policy's (mean) success, its loss
    against nominal (points of success) and its margin over GeometricPlanner."""
    if not seeds_of:
        return {}
    learned, geo = success["learned"], success["geometric"]
    return {
        f: {
            "learned": learned[f"{f}/mid"],
            "loss_vs_nominal": learned["none/-"] - learned[f"{f}/mid"],
            "vs_geometric": learned[f"{f}/mid"] - geo[f"{f}/mid"],
            "worst_seed_loss": max(success[p]["none/-"] - success[p][f"{f}/mid"] for p in seeds_of),
        }
        for f in FAULTS
    }


def _report(result: dict, planners: list[str], figs: list[str], models: list[str]) -> str:
    seeds = result["learned_seeds"]
    policy = (
        "Policy: " + ", ".join(f"`{m}` (learned[{i}])" for i, m in enumerate(models)) + "; `learned` is their mean."
        if models
        else "No learned policy (pass `--model`)."
    )
    lines = [
        "# Robustness",
        "",
        policy,
        f"Suite: {len(result['galleries'])} galleries x {result['seeds']} seeds per condition."
        + ("" if result["follow"] else " GeometricPlanner and the oracle do not follow their agents (--no-follow)."),
        "",
        "## Formation feedback under disturbance (the paper's gallery, largest after 2 s)",
        "",
        "| condition | formation error, linkage (m) | virtual structure (m) | tracking, linkage (m) "
        "| virtual structure (m) |",
        "|---|---:|---:|---:|---:|",
    ]
    sc = result["scenario"]
    for c in result["conditions"]:
        fe, tr = sc["formation_error_m"], sc["tracking_error_m"]
        lines.append(
            f"| {c} | {fe['linkage'][c]:.4f} | {fe['virtual_structure'][c]:.4f} "
            f"| {tr['linkage'][c]:.4f} | {tr['virtual_structure'][c]:.4f} |"
        )
    lines += ["", "## Suite success by fault and severity", "", "| condition | " + " | ".join(planners) + " |"]
    lines.append("|---|" + "---:|" * len(planners))
    if len(models) > 1:
        lines[-2] = lines[-2].replace(" learned |", f" learned, mean of {len(models)} seeds [t 95 %] | each seed |")
        lines[-1] += "---:|"
    for c in result["conditions"]:
        cells = []
        for p in planners:
            if p == "learned" and len(models) > 1:
                m, lo, hi = seeds["mean_ci95"][c]
                each = " / ".join(f"{result['suite_success'][f'learned[{i}]'][c]:.3f}" for i in range(len(models)))
                cells += [f"{m:.3f} [{lo:.2f}, {hi:.2f}]", each]
                continue
            lo, hi = result["suite_ci95"][p if p != "learned" else "learned[0]"][c]
            cells.append(f"{result['suite_success'][p][c]:.3f} [{lo:.2f}, {hi:.2f}]")
        lines.append(f"| {c} | " + " | ".join(cells) + " |")
    if result["targets_mid"]:
        lines += [
            "",
            "## The learned policy at the middle severity",
            "",
            "| fault | success | loss vs nominal (points) | worst seed's loss | vs GeometricPlanner (points) |",
            "|---|---:|---:|---:|---:|",
        ]
        for f, t in result["targets_mid"].items():
            lines.append(
                f"| {f} | {t['learned']:.3f} | {100 * t['loss_vs_nominal']:+.1f} | {100 * t['worst_seed_loss']:+.1f} "
                f"| {100 * t['vs_geometric']:+.1f} |"
            )
    lines += ["", "## Failed suite episodes (gallery, disturbance seed)", ""]
    for p, conds in result["suite_failures"].items():
        if conds:
            lines.append(f"- **{p}**: " + "; ".join(f"{c}: {', '.join(g)}" for c, g in conds.items()))
    if not any(result["suite_failures"].values()):
        lines.append("None.")
    lines += ["", *[f"![{f}]({f})" for f in figs], ""]
    return "\n".join(lines)
