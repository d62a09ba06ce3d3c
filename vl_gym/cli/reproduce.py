"""The ``vl-gym`` command.

- ``vl-gym reproduce [--out DIR]``: run the paper's five simulations, write PNG figures and
  ``summary.md``.
- ``vl-gym simulate CONFIG [--plot FILE]``: run one scenario (a path or a built-in name) and
  print its metrics as JSON.
- ``vl-gym train ...``, ``vl-gym evaluate ...`` and ``vl-gym bench ...``: see ``vl_gym.train``,
  ``vl_gym.evaluate`` and ``vl_gym.bench`` (``vl-gym train --help``).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from .scenarios import Trajectory, builtin_scenarios, load_scenario, run_scenario

PAPER_ORDER = ["circle_9", "gallery_2link", "circle_5", "gallery_3link", "gallery_virtual_structure"]


def _fmt(x) -> str:
    if x is None:
        return "never"
    if isinstance(x, float):
        return f"{x:.3g}"
    return str(x)


def _scenario_rows(tr: Trajectory) -> list[tuple[str, str]]:
    m = tr.metrics
    c = m["communication"]
    return [
        ("in formation (max error <= tolerance) from", f"{_fmt(m['formation_time_s'])} s"),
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


def reproduce(out: Path) -> Path:
    """Run the paper's five scenarios into ``out``; return the path of ``summary.md``."""
    from . import plots

    out.mkdir(parents=True, exist_ok=True)
    runs: dict[str, Trajectory] = {}
    lines = ["# vl-gym: reproduction of the paper's simulations", ""]
    for i, name in enumerate(PAPER_ORDER, 1):
        t0 = time.perf_counter()
        tr = run_scenario(name)
        runs[name] = tr
        figs = plots.save_scenario_figures(tr, out)
        print(
            f"[{i}/{len(PAPER_ORDER)}] {name}: {len(tr.t) - 1} steps in {time.perf_counter() - t0:.2f} s "
            f"-> {', '.join(p.name for p in figs)}",
            flush=True,
        )
        lines += [f"## {name}", "", tr.config.get("description", ""), "", "| figure | value |", "|---|---|"]
        lines += [f"| {k} | {v} |" for k, v in _scenario_rows(tr)]
        lines += [""] + [f"![{p.stem}]({p.name})" for p in figs] + [""]
    fig = plots.plot_communication([runs[n] for n in PAPER_ORDER])
    fig.savefig(out / "communication.png", dpi=120)
    lines += ["## Cross-checks", "", "| check | value |", "|---|---|"]
    lines += [f"| {k} | {v} |" for k, v in _cross_checks(runs)]
    lines += ["", "## Communication", "", "![communication](communication.png)", ""]
    summary = out / "summary.md"
    summary.write_text("\n".join(lines))
    print(f"wrote {summary}")
    return summary


def simulate(config: str, plot: str | None) -> dict:
    """Run one scenario; print its metrics; optionally save its trajectory figure."""
    tr = run_scenario(config)
    print(json.dumps(tr.metrics, indent=2))
    if plot:
        from . import plots

        plots.plot_trajectory(tr).savefig(plot, dpi=120)
        print(f"wrote {plot}", file=sys.stderr)
    return tr.metrics


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] in ("train", "evaluate", "bench"):
        # These parse their own arguments (and import torch only when asked for).
        from importlib import import_module

        try:
            return import_module(f"vl_gym.{argv[0]}").main(argv[1:])
        except ValueError as e:
            print(f"vl-gym {argv[0]}: error: {e}", file=sys.stderr)
            return 2
    parser = argparse.ArgumentParser(prog="vl-gym", description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    rep = sub.add_parser("reproduce", help="run the paper's five simulations, write figures and summary.md")
    rep.add_argument("--out", default="reproduce", type=Path, help="output directory (default: ./reproduce)")
    sim = sub.add_parser("simulate", help="run one scenario and print its metrics")
    sim.add_argument("config", help=f"a .toml/.json path or one of: {', '.join(builtin_scenarios())}")
    sim.add_argument("--plot", help="write the trajectory figure to this PNG")
    sub.add_parser("train", help="train a policy (vl-gym train --help)")
    sub.add_parser("evaluate", help="evaluate a policy against the analytic planners (vl-gym evaluate --help)")
    sub.add_parser("bench", help="environment throughput, every row in one run (vl-gym bench --help)")
    args = parser.parse_args(argv)
    try:
        if args.command == "reproduce":
            reproduce(args.out)
        elif args.command == "simulate":
            simulate(args.config, args.plot)
    except ValueError as e:
        print(f"vl-gym: error: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
