"""``vl-gym robustness``: the scenarios and the gallery suite under each fault at three severities."""

from __future__ import annotations

from pathlib import Path

from .paths import output_dir


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "robustness",
        help="the paper's scenarios and the gallery suite under each fault class at three severities",
        description="Formation and tracking error of the virtual linkage against the virtual structure, and "
        "success of GeometricPlanner, the oracle, PaperSchedule and (with --model) a learned policy, under velocity "
        "and localisation noise, drift, limits, lost agents, dropouts and lost or late broadcasts.",
    )
    p.add_argument(
        "--model",
        nargs="+",
        default=[],
        help="trained model.zip files to include, e.g. the seeds of one run (their env config is used)",
    )
    p.add_argument("--out", type=Path, default=Path("robustness"), help="output folder, created if missing")
    p.add_argument("--galleries", help="comma-separated suite galleries (default: all)")
    p.add_argument("--seeds", type=int, default=2, help="episodes per suite gallery and condition (default 2)")
    p.add_argument("--scenario-seeds", type=int, default=3, help="runs per scenario and condition (default 3)")
    p.add_argument(
        "--no-follow",
        action="store_true",
        help="GeometricPlanner and the oracle fly their plan's speed even while the agents trail behind",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar (default: one on stderr if a terminal)")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..lab.robustness import study

    missing = [m for m in args.model if not Path(m).is_file()]
    if missing:
        raise ValueError(f"--model: no such file {missing[0]!r}")
    galleries = None if args.galleries is None else [g.strip() for g in args.galleries.split(",") if g.strip()]
    output_dir("--out", args.out)
    progress = False if args.no_progress else None
    follow = not args.no_follow
    study(args.model, args.out, galleries, args.seeds, args.scenario_seeds, follow=follow, progress=progress)
    return 0
