"""Exported policies (``vl-gym export``) flown by ONNX Runtime, and the pretrained one shipped with the package.

``OnnxPolicy(path).predict(obs)`` acts as SB3's ``predict(obs, deterministic=True)`` on the run's
normalised observations did, from raw observations; ``.env_config`` is the env it was trained for.
``load_pretrained()`` is the default training run's policy, trained and evaluated as its
``.provenance`` records (``vl_gym/pretrained/<name>/provenance.json``). No torch is needed.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from . import _core
from .config import DEFAULT_RUN, RENAMED, config_error

ENV_CONFIG_KEY = "vl_gym.env_config"
"""The metadata key of an exported graph's env config (JSON, every key)."""

PRETRAINED = Path(__file__).parent / "pretrained"
"""The shipped policies, one folder each: ``model.zip``, ``vecnormalize.pkl`` and ``config.json`` as
``vl-gym train`` wrote them, ``policy.onnx`` and ``provenance.json``."""


class OnnxPolicy:
    """An exported policy run by ONNX Runtime: ``predict(obs, deterministic=True)`` like SB3's and
    the planners', and ``env_config``, the env it was trained for."""

    provenance: dict[str, Any] | None = None
    """How a shipped policy was made (:func:`load_pretrained`); ``None`` for any other file."""

    def __init__(self, path: str | Path):
        import onnxruntime as ort

        if not Path(path).is_file():
            raise config_error("path", f"no such file {str(path)!r}")
        try:
            self.session = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
        except Exception as e:  # ONNX Runtime raises its own exception types
            raise config_error("path", f"cannot load {str(path)!r} as an ONNX model: {e}") from None
        meta = self.session.get_modelmeta().custom_metadata_map
        if ENV_CONFIG_KEY not in meta:
            raise config_error("path", f"{str(path)!r} was not written by vl-gym export (no {ENV_CONFIG_KEY})")
        self.env_config: dict[str, Any] = json.loads(meta[ENV_CONFIG_KEY])

    def predict(self, obs, state=None, episode_start=None, deterministic: bool = True):
        obs = np.asarray(obs, np.float32)
        batch = obs.reshape(1, -1) if obs.ndim == 1 else obs
        (action,) = self.session.run(["action"], {"obs": batch})
        return (action[0] if obs.ndim == 1 else action), state


def rust_actions(path: str | Path, obs) -> np.ndarray:
    """The actions of the exported policy at ``path`` for each row of ``obs``, run by the simulator's
    own reader of the graphs ``vl-gym export`` writes (in Rust, no ONNX runtime)."""
    return _core.onnx_actions(str(path), np.ascontiguousarray(obs, np.float32).reshape(-1, np.shape(obs)[-1]))


def rust_flight(path: str | Path, config: dict[str, Any], seed: int) -> dict[str, Any]:
    """One episode of the env ``config`` (every key, e.g. an ``OnnxPolicy``'s ``env_config``) from
    ``seed``, flown by the exported policy at ``path`` entirely in Rust (env and graph): its
    ``obs`` rows (the reset's first), ``actions`` rows and whether it ``terminated``."""
    return _core.onnx_flight(str(path), json.dumps(config), seed)


def pretrained_dir(name: str = DEFAULT_RUN) -> Path:
    """The folder of the shipped policy ``name``; ``ConfigError`` listing the shipped ones if none."""
    names = sorted(p.parent.name for p in PRETRAINED.glob("*/provenance.json"))
    if name in RENAMED and name not in names:
        raise config_error("pretrained", f"no pretrained policy {name!r}: it was renamed {RENAMED[name]!r}")
    if name not in names:
        raise config_error("pretrained", f"no pretrained policy {name!r}; shipped: {', '.join(names) or 'none'}")
    return PRETRAINED / name


def load_pretrained(name: str = DEFAULT_RUN) -> OnnxPolicy:
    """The shipped policy ``name`` as an :class:`OnnxPolicy`, with its ``.provenance`` (config, seed,
    commit and the evaluation it scored)."""
    folder = pretrained_dir(name)
    policy = OnnxPolicy(folder / "policy.onnx")
    policy.provenance = json.loads((folder / "provenance.json").read_text())
    return policy
