"""``vl-gym sweep``: train and evaluate a grid of configs on Ray Tune (see :mod:`vl_gym.lab.sweep`)."""

from __future__ import annotations

from pathlib import Path

from .paths import output_dir


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "sweep",
        help="train + evaluate a grid of configs on Ray Tune (vl-gym sweep --help)",
        description="Train + evaluate a grid of configs on Ray Tune.",
    )
    p.add_argument("--config", default="configs/train/sweep.toml", help="sweep config (TOML or JSON)")
    p.add_argument("--address", help="join this Ray cluster (default: start a local one)")
    p.add_argument(
        "--runs-dir", default="runs", help="output in <runs-dir>/<sweep name>/, created if missing (default: runs)"
    )
    p.add_argument(
        "--resume",
        action="store_true",
        help="go on with the interrupted study of this config: finished trials kept, unfinished ones run again",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar (each trial is printed anyway)")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..lab.sweep import load_sweep, sweep

    output_dir("--runs-dir", Path(args.runs_dir) / load_sweep(args.config)["name"])
    sweep(args.config, args.address, args.runs_dir, resume=args.resume, progress=False if args.no_progress else None)
    return 0
