"""``vl-gym evaluate``: a policy against the analytic planners (see :mod:`vl_gym.lab.evaluate`)."""

from __future__ import annotations

from pathlib import Path

from .paths import output_dir, output_file


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "evaluate",
        description="Evaluate a policy against the analytic planners.",
        help="evaluate a policy against the analytic planners (vl-gym evaluate --help)",
    )
    p.add_argument(
        "--model",
        help="runs/<name>/model.zip, or pretrained (the shipped default policy; report in runs/pretrained/); "
        "omit to evaluate the baselines only",
    )
    p.add_argument(
        "--n-galleries", type=int, default=25, help="held-out random galleries per family and difficulty (default 25)"
    )
    p.add_argument("--difficulties", default="0,0.5,1", help="comma-separated, each in [0, 1] (default 0,0.5,1)")
    p.add_argument(
        "--adversarial",
        type=int,
        default=0,
        metavar="N",
        help="also N certified mutants of the suite's and random galleries, and galleries climbed against the "
        "policy (default 0: none)",
    )
    p.add_argument("--out", type=Path, help="output directory, created if missing (default: the model's run directory)")
    p.add_argument(
        "--json", type=Path, help="also write the headline figures to this JSON file (its folder created if missing)"
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar (default: one on stderr if a terminal)")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..lab.evaluate import check_settings, evaluate

    try:
        difficulties = tuple(float(x) for x in args.difficulties.split(","))
    except ValueError:
        raise ValueError(f"--difficulties: expected numbers separated by commas, got {args.difficulties!r}") from None
    check_settings(
        args.n_galleries,
        difficulties,
        adversarial=args.adversarial,
        name=lambda setting: "--" + setting.replace("_", "-"),
    )
    output_dir("--out", args.out)
    output_file("--json", args.json)
    progress = False if args.no_progress else None
    evaluate(
        args.model,
        args.n_galleries,
        difficulties,
        args.out,
        json_path=args.json,
        adversarial=args.adversarial,
        progress=progress,
    )
    return 0
