"""Run a paper scenario and get its trajectory as numpy arrays."""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from . import _core
from .config import DEFAULT_RUN, config_error, to_json, tomllib

ConfigLike = str | os.PathLike | Mapping[str, Any]


def builtin_scenarios() -> dict[str, str]:
    """The paper's five scenarios as ``{name: toml_text}`` (also in ``configs/scenarios/``)."""
    return dict(_core.builtin_scenarios())


def _config_text(config: ConfigLike) -> tuple[str, str]:
    """(text, format) for a path, a built-in scenario name or a dict, a policy's model resolved
    (see :func:`_with_model_path`)."""
    if isinstance(config, Mapping):
        # A NaN or an infinity has no JSON spelling: named by its key here, not "invalid JSON" in the core.
        return _with_model_path(to_json(dict(config)), "json", Path.cwd())
    if isinstance(config, (str, os.PathLike)):
        path = Path(config)
        if path.suffix in (".toml", ".json"):
            if not path.is_file():
                raise ValueError(f"scenario config {str(path)!r} does not exist")
            text = path.read_text()
            if path.suffix == ".json":
                text = _checked_json(text)
            return _with_model_path(text, path.suffix[1:], path.resolve().parent)
        builtins = _core.builtin_scenarios()
        if str(config) in builtins:
            return _with_model_path(builtins[str(config)], "toml", Path.cwd())
        raise ValueError(
            f"{str(config)!r} is neither a .toml/.json file nor a built-in scenario ({', '.join(sorted(builtins))})"
        )
    raise TypeError(f"config must be a path, a scenario name or a dict, not {type(config).__name__}")


def _checked_json(text: str) -> str:
    """JSON ``text`` whose ``NaN`` or ``Infinity`` (Python's spellings, which JSON lacks) is a
    ``ConfigError`` naming its key; text that does not parse is left for the core to report."""
    try:
        cfg = json.loads(text)
    except ValueError:
        return text
    to_json(cfg)
    return text


def _with_model_path(text: str, fmt: str, base: Path) -> tuple[str, str]:
    """A policy's ``schedule.model`` as a file the core can open: ``pretrained`` (or
    ``pretrained:NAME``) is the shipped policy's graph, a relative path is relative to ``base``
    (the config file's folder, else the working directory). Other configs pass unchanged; one
    that does not parse is left for the core to report."""
    try:
        cfg = tomllib.loads(text) if fmt == "toml" else json.loads(text)
        schedule = cfg["schedule"]
        model = schedule["model"] if schedule["kind"] == "policy" else None
    except (ValueError, KeyError, TypeError):
        return text, fmt
    if not isinstance(model, str) or not model:
        return text, fmt
    if model == "pretrained" or model.startswith("pretrained:"):
        from .policy import pretrained_dir

        path = pretrained_dir(model.partition(":")[2] or DEFAULT_RUN) / "policy.onnx"
    else:
        path = base / Path(model).expanduser()
    if not path.is_file():
        raise config_error("schedule.model", f"no such file {str(path)!r} (a path, or 'pretrained[:NAME]')")
    schedule["model"] = str(path)
    return to_json(cfg), "json"


def load_scenario(config: ConfigLike) -> dict[str, Any]:
    """Validate a scenario config without running it; return it with every default filled in.

    ``config`` is a ``.toml``/``.json`` path, a built-in name (see :func:`builtin_scenarios`)
    or a dict. Raises ``ValueError`` naming the offending key."""
    return json.loads(_core.load_scenario(*_config_text(config)))


@dataclass
class Trajectory:
    """One scenario run. Arrays are indexed by sample (time) first; units are SI.

    ``positions``/``placeholders`` [T, N, 2] (m); ``pose_desired``/``pose_commanded``/
    ``pose_fitted`` [T, 3] as (x m, y m, psi rad); ``link_frames`` [T, k, 3] fitted chain
    frames; ``theta_desired``/``theta_real`` [T, k-1] (rad); ``tracking_max``/``tracking_mean``
    [T] agent-to-placeholder distance (m); ``formation_error`` [T] the commanded shape fitted
    rigidly onto the agents, its largest residual (m: the shape's error, not the pose's);
    ``attitude_error`` [T] fitted minus desired psi (rad);
    ``clearance`` [T, N] and ``min_clearance`` [T] (m, negative inside a wall);
    ``wall_collisions`` [T] agents touching a wall; ``agent_collisions`` [T] overlapping pairs;
    ``lead_limited`` [T] formation feedback active; on the paper's gallery (which has a course),
    ``coverage`` [T] the formation's width across the centre line (m, NaN elsewhere) and
    ``past_exit`` [T] the agents past the exit.

    A scenario flown by a policy is sampled every env step (``frame_skip * dt``), ends when every
    agent is past the exit, and keeps the env config it flew as ``env_config``."""

    t: np.ndarray
    positions: np.ndarray
    placeholders: np.ndarray
    pose_desired: np.ndarray
    pose_commanded: np.ndarray
    pose_fitted: np.ndarray
    link_frames: np.ndarray
    theta_desired: np.ndarray
    theta_real: np.ndarray
    tracking_max: np.ndarray
    tracking_mean: np.ndarray
    formation_error: np.ndarray
    attitude_error: np.ndarray
    clearance: np.ndarray
    min_clearance: np.ndarray
    wall_collisions: np.ndarray
    agent_collisions: np.ndarray
    lead_limited: np.ndarray
    coverage: np.ndarray
    past_exit: np.ndarray
    links: list[list[int]]
    walls: list[list[list[float]]]
    metrics: dict[str, Any] = field(default_factory=dict)
    config: dict[str, Any] = field(default_factory=dict)
    env_config: dict[str, Any] | None = None

    @property
    def collisions(self) -> np.ndarray:
        """Collisions per sample: agents touching a wall plus overlapping agent pairs."""
        return self.wall_collisions.astype(np.int64) + self.agent_collisions

    @property
    def exit_time_s(self) -> float | None:
        """When every agent was first past the course's exit (s); ``None`` if never or no course."""
        n = self.positions.shape[1]
        done = np.flatnonzero(self.past_exit >= n)
        return float(self.t[done[0]]) if done.size else None

    @property
    def name(self) -> str:
        """The scenario's name."""
        return self.config.get("name", "")


def run_scenario(config: ConfigLike) -> Trajectory:
    """Run a scenario (a ``.toml``/``.json`` path, a built-in name or a dict) to its end.

    Returns a :class:`Trajectory`; raises ``ValueError`` naming the key of a bad config."""
    raw = _core.run_scenario(*_config_text(config))
    metrics = json.loads(raw.pop("metrics_json"))
    cfg = json.loads(raw.pop("config_json"))
    env = raw.pop("env_config_json", None)
    return Trajectory(**raw, metrics=metrics, config=cfg, env_config=None if env is None else json.loads(env))
