"""``vl-gym simulate CONFIG [--plot FILE]``: run one scenario (a path or a built-in name), print its metrics as JSON."""

from __future__ import annotations

import json
import sys

from ..scenarios import builtin_scenarios, run_scenario
from .paths import output_file


def register(subparsers) -> None:
    p = subparsers.add_parser("simulate", help="run one scenario and print its metrics")
    p.add_argument("config", help=f"a .toml/.json path or one of: {', '.join(builtin_scenarios())}")
    p.add_argument("--plot", help="write the trajectory figure to this PNG (its folder created if missing)")
    p.set_defaults(func=run)


def run(args) -> int:
    output_file("--plot", args.plot, figure=True)
    simulate(args.config, args.plot)
    return 0


def simulate(config: str, plot: str | None) -> dict:
    """Run one scenario; print its metrics; optionally save its trajectory figure."""
    tr = run_scenario(config)
    print(json.dumps(tr.metrics, indent=2))
    if plot:
        from ..lab import plots

        plots.plot_trajectory(tr).savefig(plot, dpi=120)
        print(f"wrote {plot}", file=sys.stderr)
    return tr.metrics
