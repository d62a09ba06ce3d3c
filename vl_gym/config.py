"""Gallery-environment configs: a TOML/JSON file or dict, overridden by keyword arguments.

Every key of the Rust ``EnvConfig`` can be given as a keyword; nested tables merge
(``reward={"coverage": 1.0}`` changes one weight). Shorthands:

- ``gallery="random" | "paper" | "suite:NAME" | "pool:N"`` (a hand-designed gallery of
  ``configs/galleries/``, see :func:`vl_gym.suite_galleries`; ``N`` random galleries built when
  the env is made, one drawn per episode, so resets build nothing) or a dict
  (``{"kind": "walls", "walls": [...], "centerline": [...]}``,
  ``{"kind": "pool", "size": 1024, "seed": 0, "random": {...}}``);
- ``difficulty=0.7``: the random galleries' difficulty (implies ``gallery="random"``; with a
  pool, sets its ``random.difficulty``);
- ``linkage="2link" | "3link"`` or a linkage dict.

Unknown keys are rejected by the core with a ``ValueError`` naming them.
"""

from __future__ import annotations

import copy
import json
import math
import os
import sys
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from . import _core

try:  # Python >= 3.11
    import tomllib
except ModuleNotFoundError:  # pragma: no cover
    import tomli as tomllib

LINKAGES: dict[str, dict[str, Any]] = {k: json.loads(v) for k, v in _core.named_linkages().items()}
"""The named formations (``linkage="2link"``), as the core defines them."""

ConfigError = _core.ConfigError

_CONSTANTS = _core.constants()

FAMILIES: tuple[str, ...] = tuple(_CONSTANTS["families"])
"""The random generator's families (``gallery.families`` keys), as the core names them."""

QUERY_REACH_M: float = _CONSTANTS["query_reach_m"]
"""How far the clearance queries read (m): clearances are reported up to this minus the radius."""

MAX_POOL: int = _CONSTANTS["max_pool"]
"""The most galleries a ``pool`` gallery holds."""


DEFAULT_RUN = "dagger_gallery"
"""The default training run's name: its config (``configs/train/NAME.toml``), its run folder and
the shipped policy. It is named for what trains it: DAgger from CentreLinePlanner."""

RENAMED = {"ppo_gallery": DEFAULT_RUN, "ppo_gallery_nominal": "dagger_gallery_nominal"}
"""Names of runs, configs and shipped policies before they were named for their algorithm."""


def missing_path(key: str, path: str | Path) -> ConfigError:
    """The error for a ``path`` given as ``key`` that does not exist; where a part of it is an old
    name (:data:`RENAMED`), the error says the new one."""
    parts = Path(path).parts
    for i, part in enumerate(parts):
        stem, dot, suffix = part.partition(".")
        if stem in RENAMED:
            new = Path(*parts[:i], RENAMED[stem] + dot + suffix, *parts[i + 1 :])
            return config_error(
                key, f"no such file {str(path)!r}: {stem!r} was renamed {RENAMED[stem]!r}, try {str(new)!r}"
            )
    return config_error(key, f"no such file {str(path)!r}")


def config_error(key: str, reason: str) -> ConfigError:
    """A ``ConfigError`` (a ``ValueError``) for ``key``, as the core raises them."""
    err = ConfigError(f"{key}: {reason}" if key else reason)
    err.key = key
    return err


def to_json(config: Any, key: str = "") -> str:
    """``config`` as JSON text for the core; a NaN or infinite number is a ``ConfigError`` naming its key
    (JSON has no spelling for them)."""

    def check(v: Any, k: str) -> None:
        if isinstance(v, float) and not math.isfinite(v):
            raise config_error(k, f"must be a finite number, got {v}")
        if isinstance(v, int) and abs(v) > sys.float_info.max:  # JSON readers take numbers as f64
            raise config_error(
                k, f"must be a number within ±{sys.float_info.max:g}, got an integer of {len(str(abs(v)))} digits"
            )
        if isinstance(v, Mapping):
            for name, item in v.items():
                check(item, f"{k}.{name}" if k else str(name))
        elif isinstance(v, (list, tuple)):
            for i, item in enumerate(v):
                check(item, f"{k}[{i}]")

    check(config, key)
    return json.dumps(config)


def read_config_file(path: str | os.PathLike) -> dict[str, Any]:
    """A ``.toml`` or ``.json`` file as a dict; ``ValueError`` if it is missing or of another kind."""
    p = Path(path)
    if not p.is_file():
        raise missing_path("config", p)
    if p.suffix == ".toml":
        return tomllib.loads(p.read_text())
    if p.suffix == ".json":
        return json.loads(p.read_text())
    raise config_error("config", f"file {str(p)!r} must end in .toml or .json")


def gallery_config(gallery: Any) -> dict[str, Any]:
    """Normalise a gallery shorthand (``"paper"``, ``"random"``, ``"suite:NAME"``, ``"pool:N"`` or a
    dict) to a course config."""
    if isinstance(gallery, str):
        if gallery.startswith("suite:"):
            return {"kind": "suite", "name": gallery[len("suite:") :]}
        if gallery.startswith("pool:"):
            size = gallery[len("pool:") :]
            if not size.isdigit():
                raise config_error("gallery", f"'pool:N' needs a whole number N of galleries, got {gallery!r}")
            return {"kind": "pool", "size": int(size)}
        if gallery not in ("paper", "random"):
            raise config_error(
                "gallery", f"must be 'paper', 'random', 'suite:NAME', 'pool:N' or a dict, got {gallery!r}"
            )
        return {"kind": gallery}
    if isinstance(gallery, Mapping):
        g = dict(gallery)
        g.setdefault("kind", "walls" if "walls" in g else "random")
        return g
    raise config_error(
        "gallery", f"must be 'paper', 'random', 'suite:NAME', 'pool:N' or a dict, not {type(gallery).__name__}"
    )


def _merge(base: dict[str, Any], over: Mapping[str, Any]) -> dict[str, Any]:
    for k, v in over.items():
        if isinstance(v, Mapping) and isinstance(base.get(k), dict) and k != "gallery":
            _merge(base[k], v)
        else:
            base[k] = copy.deepcopy(v)
    return base


def build_env_config(config: str | os.PathLike | Mapping[str, Any] | None = None, **kwargs: Any) -> dict[str, Any]:
    """The full env config (defaults filled) from a file or dict plus keyword overrides."""
    cfg: dict[str, Any] = {}
    if config is not None and not isinstance(config, (str, os.PathLike, Mapping)):
        raise config_error("config", f"must be a .toml/.json path, a dict or None, got {type(config).__name__}")
    if config is not None:
        cfg = read_config_file(config) if isinstance(config, (str, os.PathLike)) else copy.deepcopy(dict(config))
    kwargs = dict(kwargs)
    difficulty = kwargs.pop("difficulty", None)
    if "gallery" in kwargs:
        cfg["gallery"] = gallery_config(kwargs.pop("gallery"))
    elif "gallery" in cfg:
        cfg["gallery"] = gallery_config(cfg["gallery"])
    linkage = kwargs.pop("linkage", None)
    if isinstance(linkage, str):
        if linkage not in LINKAGES:
            raise config_error("linkage", f"must be one of {sorted(LINKAGES)} or a dict, got {linkage!r}")
        linkage = LINKAGES[linkage]
    elif linkage is not None and not isinstance(linkage, Mapping):
        raise config_error(
            "linkage", f"must be one of {sorted(LINKAGES)} or a dict, not {type(linkage).__name__} ({linkage!r})"
        )
    if linkage is not None:
        cfg["linkage"] = copy.deepcopy(dict(linkage))
    _merge(cfg, kwargs)
    if difficulty is not None:
        g = cfg.setdefault("gallery", {"kind": "random"})
        if g.get("kind") == "pool":
            g = g.setdefault("random", {})
        elif g.get("kind") != "random":
            raise config_error(
                "difficulty", f"applies to random galleries and pools only, but gallery is {g.get('kind')!r}"
            )
        g["difficulty"] = difficulty
    # The core fills defaults and rejects unknown keys and bad values (naming the key).
    return json.loads(_core.env_config(to_json(cfg)))


def memory_estimate(config: Mapping[str, Any], num_envs: int = 1) -> float:
    """The bytes a batch of ``num_envs`` envs of ``config`` allocates, as the memory budget
    (``memory_budget_mb``) estimates it before building anything."""
    if isinstance(num_envs, bool) or not isinstance(num_envs, int) or not 1 <= num_envs < 2**63:
        raise config_error("num_envs", f"must be an integer in [1, 2**63 - 1], got {num_envs!r}")
    return _core.memory_estimate(to_json(config), num_envs)


def suite_galleries() -> dict[str, str]:
    """The hand-designed benchmark galleries (``gallery="suite:NAME"``) as ``{name: description}``."""
    return dict(_core.suite_galleries())
