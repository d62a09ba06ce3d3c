"""``vl-gym bench``: environment throughput, every row in one run (see :mod:`vl_gym.lab.bench`)."""

from __future__ import annotations

import json
import math

from .paths import output_file


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "bench",
        help="environment throughput, every row in one run (vl-gym bench --help)",
        description="Throughput of the gallery environments, every row measured in the same run.",
    )
    p.add_argument("--quick", action="store_true", help="fewer, shorter rows")
    p.add_argument("--seconds", type=float, help="time per row (default 2, or 0.5 with --quick)")
    p.add_argument("--json", help="also write the results to this file (its folder created if missing)")
    p.add_argument("--no-sb3", action="store_true", help="skip the PPO training rows")
    p.add_argument("--plot", help="write steps/s against B to this PNG (its folder created if missing)")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..lab import bench

    if args.seconds is not None and not 0 < args.seconds < math.inf:
        raise ValueError(f"--seconds: must be > 0 and finite, got {args.seconds}")
    # Checked (and their folders made) now, not after the minutes of benchmarking.
    output_file("--json", args.json)
    output_file("--plot", args.plot, figure=True)
    result = bench.run(args.quick, args.seconds, sb3=not args.no_sb3)
    for k, v in result["ratios"].items():
        print(f"{k}: {v:.2f}x")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(result, f, indent=2)
    if args.plot:
        bench.plot(result, args.plot)
    return 0
