"""``vl-gym check GALLERY``: is a gallery passable for the formation, with what margin and where
is it tightest (exit code 0 if passable, 1 if not)."""

from __future__ import annotations

import json
import math
from pathlib import Path

from ..certificate import check_gallery
from ..config import read_config_file
from .paths import output_file


def register(subparsers) -> None:
    p = subparsers.add_parser("check", help="certify that a gallery can be flown (passability, margin, bottleneck)")
    p.add_argument("gallery", help="a .toml/.json gallery (or env config with a gallery), or paper, random, suite:NAME")
    p.add_argument("--config", help="env config (TOML or JSON) whose formation flies it (default: the default env)")
    p.add_argument("--seed", type=int, default=0, help="seed of a random gallery's draw")
    p.add_argument("--json", help="write the whole certificate (the path included) to this file")
    p.add_argument("--no-progress", action="store_true", help="no progress bar (default: one on stderr if a terminal)")
    p.set_defaults(func=run)


def run(args) -> int:
    output_file("--json", args.json)
    gallery = args.gallery
    if Path(gallery).suffix in (".toml", ".json"):
        table = read_config_file(gallery)
        gallery = table.get("gallery", table)
    from ..lab.progress import bar

    with bar(1, "certifying", False if args.no_progress else None, unit="gallery") as shown:
        cert = check_gallery(gallery, seed=args.seed, config=args.config)
        shown.update(1)
    b = cert["bottleneck"]
    verdict = "passable" if cert["passable"] else "NOT passable"
    print(f"{verdict}: margin {1000 * cert['margin_m']:.1f} mm")
    print(
        f"bottleneck at s = {b['s']:.2f} m: tip {1000 * b['lateral_m']:+.0f} mm off the centre line, heading "
        f"{math.degrees(b['heading_offset']):+.0f} deg off it, joint {math.degrees(b['theta']):.0f} deg; "
        f"agent {cert['bottleneck_agent']} at ({cert['bottleneck_point'][0]:.3f}, {cert['bottleneck_point'][1]:.3f})"
    )
    if args.json:
        Path(args.json).write_text(json.dumps(cert, indent=1))
    return 0 if cert["passable"] else 1
