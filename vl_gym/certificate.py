"""The passability certificate: whether a formation can fly a gallery at all, before any
planner or policy tries.

``check_gallery(gallery)`` searches the formation's configurations (the tip's place along and
across the centre line, its heading off the line, the joint angle down to ``limits.theta_min_deg``)
for the path from the start to past the exit that keeps the most clearance from the walls,
with the exact footprint (every agent's disc), then flies that path again finely. It reports::

    {"passable": bool, "margin_m": float,       # least clearance along the widest path (m);
                                                # not passable: an upper bound under check_m / 2
     "bottleneck": {"s": ..., "lateral_m": ..., "heading_offset": ..., "theta": ...},
     "bottleneck_agent": int, "bottleneck_point": [x, y],
     "path": [...], "measured": int}

A "passable" verdict is never wrong (the path is a real one); a gallery passable only by
moves finer than the lattice is reported as not passable. Use it on a gallery of one's own
before training or evaluating on it (``vl-gym check GALLERY.toml`` from the shell); ``check``
refines the lattice (keys of ``CheckConfig`` in ``src/plan/certificate.rs``: ``step_s_m``,
``step_lateral_m``, ``max_lateral_m``, ``step_heading_deg``, ``max_heading_deg``,
``step_theta_deg``, ``check_m``).
"""

from __future__ import annotations

import json
from typing import Any

from . import _core
from .config import build_env_config, config_error, gallery_config, to_json


def check_gallery(
    gallery: Any = "paper",
    check: dict[str, Any] | None = None,
    seed: int = 0,
    config: Any = None,
    **env_keys: Any,
) -> dict[str, Any]:
    """The certificate of ``gallery`` (any ``gallery`` config; a random one is drawn with
    ``seed``) for the formation of the env config ``config`` / ``env_keys`` (its linkage,
    ``agents.radius_m`` and ``limits.theta_min_deg``). Bad input is a ``ConfigError`` naming
    its key (``check.step_s_m``, ``gallery.walls[0].points``, ...)."""
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2**64:
        raise config_error("seed", f"must be an integer in [0, 2**64), got {seed!r}")
    cfg = build_env_config(config, gallery=gallery_config(gallery), **env_keys)
    text = _core.check_gallery(json.dumps(cfg), to_json(check or {}, "check"), seed)
    return json.loads(text)
