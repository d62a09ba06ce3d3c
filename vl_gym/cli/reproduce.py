"""``vl-gym reproduce [--out DIR]``: run the paper's five simulations and its gallery flown by the
shipped learned planner beside Eqs. 13-15; write PNG figures and ``summary.md``."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from ..scenarios import Trajectory, builtin_scenarios, load_scenario, run_scenario
from .paths import output_dir


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "reproduce",
        help="run the paper's five simulations and the learned planner beside Eqs. 13-15, write figures and summary.md",
    )
    p.add_argument(
        "--out", default="reproduce", type=Path, help="output directory, created if missing (default: ./reproduce)"
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar (default: one on stderr if a terminal)")
    p.set_defaults(func=run)


def run(args) -> int:
    output_dir("--out", args.out)
    reproduce(args.out, progress=False if args.no_progress else None)
    return 0


def _fmt(x, unit: str = "") -> str:
    if x is None:
        return "never"
    if isinstance(x, float):
        return f"{x:.3g}{unit}"
    return f"{x}{unit}"


def _scenario_rows(tr: Trajectory) -> list[tuple[str, str]]:
    m = tr.metrics
    c = m["communication"]
    return [
        ("in formation (max error <= tolerance) from", _fmt(m["formation_time_s"], " s")),
        ("max tracking error after settling", f"{_fmt(m['tracking_error_max_after_settle_m'])} m"),
        ("max attitude error after settling", f"{_fmt(m['attitude_error_max_after_settle_deg'])} deg"),
        ("max joint-angle error after settling", f"{_fmt(m['joint_error_max_after_settle_deg'])} deg"),
        ("min clearance", "no walls" if m["min_clearance_m"] is None else f"{_fmt(m['min_clearance_m'])} m"),
        ("collisions (agent-wall, agent-agent, summed over steps)", f"{m['wall_collisions']}, {m['agent_collisions']}"),
        ("reconfigurations / bits broadcast", f"{m['reconfigurations']} / {m['bits_broadcast']}"),
        (
            "bits per reconfiguration, linkage vs structure",
            f"{c['bits_per_reconfig_linkage']} vs {c['bits_per_reconfig_vs']}",
        ),
        ("bandwidth ratio B_VL / B_VS = k / 3N", f"{c['ratio']:.4f}"),
        ("largest per-server load of the scheme used", f"{m['max_server_load']} agents"),
        ("degrees of freedom", str(m["dof"])),
    ]


def _cross_checks(runs: dict[str, Trajectory]) -> list[tuple[str, str]]:
    """Claims that compare runs: 3 links with a straight joint 2 vs 2 links; the straight line."""
    three = load_scenario("gallery_3link")
    three["schedule"]["theta_keyframes"][1] = [[0.0, 180.0]]
    diff = np.abs(run_scenario(three).positions - runs["gallery_2link"].positions).max()
    line = load_scenario("gallery_2link")
    line["schedule"]["theta_keyframes"] = [[[0.0, 180.0]]]
    lm = run_scenario(line).metrics
    return [
        ("gallery_3link with theta_2 = 180 deg vs gallery_2link, max position difference", f"{diff:.3g} m"),
        (
            "line held at 180 deg through the gallery: agent-wall collisions, min clearance",
            f"{lm['wall_collisions']}, {lm['min_clearance_m']:.3g} m",
        ),
    ]


def _side_by_side(runs: dict[str, Trajectory]) -> list[str]:
    """The table of one gallery flown by several planners (``{label: run}``)."""
    lines = [
        "| planner | all agents past the exit at | agents past it at the end | time in collision | min clearance "
        "| mean width across the corridor (to the exit) | largest formation error | largest tracking error "
        "| sampled every |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for label, tr in runs.items():
        period = float(tr.t[1] - tr.t[0])
        n = tr.positions.shape[1]
        before = tr.past_exit < n  # until every agent is past the exit
        exit_s = tr.exit_time_s
        row = [
            label,
            f"{exit_s:.1f} s" if exit_s is not None else f"not within {tr.t[-1]:.0f} s",
            f"{tr.past_exit[-1]} of {n}",
            f"{np.count_nonzero(tr.collisions) * period:.2f} s",
            f"{tr.metrics['min_clearance_m']:.3f} m",
            f"{np.mean(tr.coverage[before]):.3f} m",
            f"{tr.formation_error.max():.2g} m",
            f"{tr.tracking_max.max():.2g} m",
            f"{period:g} s",
        ]
        lines.append("| " + " | ".join(row) + " |")
    return lines


def reproduce(out: Path, progress: bool | None = None) -> Path:
    """Run the built-in scenarios into ``out``; return the path of ``summary.md``. ``progress``:
    a bar of the scenarios (see :mod:`vl_gym.lab.progress`)."""
    from ..lab import plots
    from ..lab.progress import bar

    order = list(builtin_scenarios())  # the crate's order: the paper's, then the learned planner
    out.mkdir(parents=True, exist_ok=True)
    runs: dict[str, Trajectory] = {}
    lines = ["# vl-gym: reproduction of the paper's simulations", ""]
    shown = bar(len(order), "reproduce", progress, unit="scenario")
    for i, name in enumerate(order, 1):
        t0 = time.perf_counter()
        shown.set_postfix_str(name)
        tr = run_scenario(name)
        shown.update(1)
        runs[name] = tr
        figs = plots.save_scenario_figures(tr, out)
        print(
            f"[{i}/{len(order)}] {name}: {len(tr.t) - 1} steps in {time.perf_counter() - t0:.2f} s "
            f"-> {', '.join(p.name for p in figs)}",
            flush=True,
        )
        lines += [f"## {name}", "", tr.config.get("description", ""), "", "| figure | value |", "|---|---|"]
        lines += [f"| {k} | {v} |" for k, v in _scenario_rows(tr)]
        lines += [""] + [f"![{p.stem}]({p.name})" for p in figs] + [""]
    plt = plots.pyplot()
    shown.close()
    fig = plots.plot_communication([tr for tr in runs.values() if tr.env_config is None])
    fig.savefig(out / "communication.png", dpi=120)
    plt.close(fig)
    pair = {"Eqs. 13-15": runs["gallery_2link"], "learned (shipped policy)": runs["gallery_learned"]}
    fig = plots.plot_planners_on_gallery(pair)
    fig.savefig(out / "gallery_learned_vs_eqs.png", dpi=110)
    plt.close(fig)
    lines += ["## The paper's gallery: the learned planner beside Eqs. 13-15", ""]
    lines += _side_by_side(pair)
    lines += [
        "",
        "Both simulate at dt = 0.01 s with the same agents and controller; the learned planner acts (and is "
        "recorded) every env step. The exit is the env's: every agent past the end of the constriction. "
        "Eqs. 13-15 fly at 0.2 m/s for the paper's 20 s, so the arrow's tail is still short of it at the end.",
    ]
    lines += ["", "![gallery_learned_vs_eqs](gallery_learned_vs_eqs.png)", ""]
    lines += ["## Cross-checks", "", "| check | value |", "|---|---|"]
    lines += [f"| {k} | {v} |" for k, v in _cross_checks(runs)]
    lines += ["", "## Communication", "", "![communication](communication.png)", ""]
    summary = out / "summary.md"
    summary.write_text("\n".join(lines))
    print(f"wrote {summary}")
    return summary
