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
    p.add_argument(
        "--n-galleries", type=int, default=25, help="held-out random galleries per family and difficulty (default 25)"
    )
    p.add_argument("--difficulties", default="0,0.5,1", help="comma-separated, each in [0, 1] (default 0,0.5,1)")
    p.add_argument("--out", type=Path, help="output directory (default: the model's run directory)")
    p.add_argument("--json", type=Path, help="also write the headline figures to this JSON file")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..evaluate import evaluate

    try:
        difficulties = tuple(float(x) for x in args.difficulties.split(","))
    except ValueError:
        raise ValueError(f"--difficulties: expected numbers separated by commas, got {args.difficulties!r}") from None
    if args.n_galleries < 1:
        raise ValueError("--n-galleries: must be >= 1")
    if not all(0.0 <= d <= 1.0 for d in difficulties):
        raise ValueError(f"--difficulties: each must lie in [0, 1], got {args.difficulties!r}")
    if args.json is not None and not args.json.parent.is_dir():
        raise ValueError(f"--json: folder {str(args.json.parent)!r} does not exist")
    evaluate(args.model, args.n_galleries, difficulties, args.out, json_path=args.json)
    return 0
