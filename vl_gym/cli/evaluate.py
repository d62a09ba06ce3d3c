"""``vl-gym evaluate``: a policy against the analytic planners (see :mod:`vl_gym.evaluate`)."""

from __future__ import annotations

from pathlib import Path


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "evaluate",
        description="Evaluate a policy against the analytic planners.",
        help="evaluate a policy against the analytic planners (vl-gym evaluate --help)",
    )
    p.add_argument("--model", help="runs/<name>/model.zip (omit to evaluate the baselines only)")
    p.add_argument("--n-galleries", type=int, default=100, help="held-out random galleries per difficulty")
    p.add_argument("--difficulties", default="0,0.25,0.5,0.75,1", help="comma-separated, each in [0, 1]")
    p.add_argument("--out", type=Path, help="output directory (default: the model's run directory)")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..evaluate import evaluate

    try:
        difficulties = tuple(float(x) for x in args.difficulties.split(","))
    except ValueError:
        raise ValueError(f"--difficulties: expected numbers separated by commas, got {args.difficulties!r}") from None
    if args.n_galleries < 1:
        raise ValueError("--n-galleries: must be >= 1")
    evaluate(args.model, args.n_galleries, difficulties, args.out)
    return 0
