"""Exported policies (``vl-gym export``) flown by ONNX Runtime, and the pretrained one shipped with the package.

``OnnxPolicy(path).predict(obs)`` acts as SB3's ``predict(obs, deterministic=True)`` on the run's
normalised observations did, from raw observations; ``.env_config`` is the env it was trained for.
``load_pretrained()`` is the default training run's policy, trained and evaluated as its
``.provenance`` records (``vl_gym/pretrained/<name>/provenance.json``). No torch is needed.

A policy reads the observation of the env it was trained for: ``pol.make_env(gallery="paper")``
builds that env (any key overridden), as does
``gym.make("vl_gym/Gallery-v0", config=pol.env_config, gallery="paper")``; an observation of
another size is a ``ValueError`` saying so.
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


def _differences(config: Any, default: Any, key: str = "") -> list[str]:
    """The dotted keys where ``config`` differs from ``default`` (a whole list counts as one)."""
    if isinstance(config, dict) and isinstance(default, dict):
        return [
            k
            for name in config
            for k in _differences(config[name], default.get(name), f"{key}.{name}" if key else name)
        ]
    return [] if config == default else [key]


class TrainedPolicy:
    """What a policy trained for one env knows of that env: ``env_config`` (every key), the size of
    the observation it reads, a check of the observations it is given, and ``make_env``."""

    env_config: dict[str, Any]
    """The env the policy was trained for, every key (see :func:`vl_gym.build_env_config`)."""

    observation_dim: int
    """The entries of one observation the policy reads."""

    def make_env(self, **overrides: Any):
        """The env this policy was trained for, as ``gym.make("vl_gym/Gallery-v0",
        config=self.env_config, **overrides)`` builds it (Gymnasium's wrappers included):
        ``overrides`` are env keys and ``gym.make`` arguments (``gallery="paper"``,
        ``render_mode="rgb_array"``, ``max_episode_steps=200``); a bad one is a ``ConfigError``."""
        import gymnasium as gym

        return gym.make("vl_gym/Gallery-v0", config=self.env_config, **overrides)

    def check_observation(self, obs: Any) -> np.ndarray:
        """``obs`` (one observation or a batch of rows) as float32, or a ``ValueError`` naming the
        env config this policy needs and how to build it, if its rows are of another size."""
        a = np.asarray(obs, np.float32)
        if a.ndim in (1, 2) and a.shape[-1] == self.observation_dim:
            return a
        got = f"shape {a.shape}" if a.ndim not in (1, 2) else f"{a.shape[-1]} entries"
        from .config import build_env_config

        keys = [
            k
            for k in _differences(self.env_config, build_env_config())
            if k.split(".")[0] in ("linkage", "sensing")  # what sizes the observation
        ]
        differs = f"; its env_config differs from the defaults in {', '.join(keys)}" if keys else ""
        raise config_error(
            "obs",
            f"has {got}, but this policy reads observations of {self.observation_dim} entries, those of the env "
            f"it was trained for{differs}. Fly it in that env: pol.make_env(**overrides), e.g. "
            "pol.make_env(gallery='paper'), or gym.make('vl_gym/Gallery-v0', config=pol.env_config, gallery='paper')",
        )


class OnnxPolicy(TrainedPolicy):
    """An exported policy run by ONNX Runtime: ``predict(obs, deterministic=True)`` like SB3's and
    the planners', ``env_config``, the env it was trained for, and ``make_env(**overrides)``,
    that env built."""

    provenance: dict[str, Any] | None = None
    """How a shipped policy was made (:func:`load_pretrained`); ``None`` for any other file."""

    def __init__(self, path: str | Path):
        import onnxruntime as ort

        if not isinstance(path, (str, Path)):
            raise config_error("path", f"must be a path to an ONNX file, got {type(path).__name__}")
        if not Path(path).is_file():
            raise config_error("path", f"no such file {str(path)!r}")
        try:
            self.session = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
        except Exception as e:  # ONNX Runtime raises its own exception types
            raise config_error("path", f"cannot load {str(path)!r} as an ONNX model: {e}") from None
        meta = self.session.get_modelmeta().custom_metadata_map
        if ENV_CONFIG_KEY not in meta:
            raise config_error("path", f"{str(path)!r} was not written by vl-gym export (no {ENV_CONFIG_KEY})")
        self.env_config = json.loads(meta[ENV_CONFIG_KEY])
        self.observation_dim = len(_core.env_spec(json.dumps(self.env_config))["observation"])

    def predict(self, obs, state=None, episode_start=None, deterministic: bool = True):
        """The action for ``obs`` (one observation or a batch), and ``state`` unchanged; an observation
        of another env's size is a ``ValueError`` saying which env this policy needs."""
        obs = self.check_observation(obs)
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
