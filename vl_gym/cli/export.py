"""``vl-gym export``: a trained policy's deterministic action as an ONNX graph (see :mod:`vl_gym.lab.export`)."""

from __future__ import annotations

from pathlib import Path

from .paths import output_file


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "export",
        description="Write a policy's deterministic action (its observation normalisation folded in) as an ONNX "
        "graph with the env config it was trained with in its metadata, and check it against SB3's.",
        help="export a trained policy as ONNX (vl-gym export --help)",
    )
    p.add_argument("--model", required=True, help="runs/<name>/model.zip")
    p.add_argument("--out", required=True, type=Path, help="the .onnx file to write (its folder created if missing)")
    p.add_argument(
        "--check", type=int, default=1024, metavar="N", help="observations of the policy's episodes to check on"
    )
    p.set_defaults(func=run)


def run(args) -> int:
    if args.out.suffix != ".onnx":
        raise ValueError(f"--out: {str(args.out)!r} must end in .onnx")
    if args.check < 1:
        raise ValueError(f"--check: must be at least 1, got {args.check}")
    if not Path(args.model).is_file():
        raise ValueError(f"--model: no such file {args.model!r}")
    output_file("--out", args.out)
    from ..lab.export import export

    r = export(args.model, args.out, args.check)
    print(
        f"wrote {r['out']} ({r['bytes'] / 1024:.0f} KiB): {r['observations']} observations -> {r['actions']} actions; "
        f"on {r['checked']} observations of its episodes it differs from SB3's predict by at most "
        f"{r['max_abs_difference']:.2g}"
    )
    return 0
