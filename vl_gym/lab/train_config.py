"""The training config: its schema (dataclasses with defaults), loading from TOML/JSON with
overrides, and the checks that name the key of a bad value before any training (kinds,
ranges, the SB3 algorithm's and policy's signatures).

Every key is documented on its dataclass; ``configs/train/dagger_gallery.toml`` is the default run.
"""

from __future__ import annotations

import inspect
import os
from dataclasses import dataclass, field, fields, is_dataclass, replace
from typing import Any

from ..config import DEFAULT_RUN, build_env_config, config_error, read_config_file
from .curriculum import CurriculumConfig
from .imitation import ImitationConfig

ALGOS = ("ppo", "sac")
# The default seed the periodic evaluation's galleries derive from (`stream_seeds(..., "eval")`,
# see vl_gym.lab.seeds): disjoint from every training stream whatever the two seeds are.
HELD_OUT_SEED = 1_000_000


@dataclass
class NormalizeConfig:
    """``VecNormalize`` of observations and rewards (``gamma``: the reward's discount)."""

    obs: bool = True
    reward: bool = True
    gamma: float = 0.99


@dataclass
class EvalConfig:
    """Periodic evaluation: every ``freq_steps`` env steps, one episode on each of the
    ``n_galleries`` galleries of ``stream_seeds(seed, n_galleries, "eval")`` (held out from
    training, see :mod:`.seeds`)."""

    freq_steps: int = 100_000
    n_galleries: int = 64
    seed: int = HELD_OUT_SEED


@dataclass
class TrainConfig:
    """One training run. ``env``: env config keys (see :mod:`vl_gym.config`); ``algo_kwargs``:
    passed to the SB3 algorithm; ``num_threads`` 0: one per core; output in ``runs_dir/name/``."""

    name: str = DEFAULT_RUN
    algo: str = "ppo"
    seed: int = 0
    total_timesteps: int = 1_000_000
    num_envs: int = 32
    num_threads: int = 0
    device: str = "cpu"
    env: dict[str, Any] = field(default_factory=dict)
    normalize: NormalizeConfig = field(default_factory=NormalizeConfig)
    algo_kwargs: dict[str, Any] = field(default_factory=dict)
    eval: EvalConfig = field(default_factory=EvalConfig)
    imitation: ImitationConfig = field(default_factory=ImitationConfig)
    curriculum: CurriculumConfig = field(default_factory=CurriculumConfig)
    checkpoint_freq_steps: int = 250_000
    runs_dir: str = "runs"


def _names(cls) -> list[str]:
    return [f.name for f in fields(cls)]


_KINDS = {bool: "true or false", int: "an integer", float: "a number", str: "a string", dict: "a table"}


def _check_kinds(cfg, prefix: str = "") -> None:
    """``ConfigError`` naming the first value of the dataclass ``cfg`` (recursively) not of its
    default's kind; an integer may stand for a float, a bool for nothing else."""
    defaults = type(cfg)()
    for name in _names(cfg):
        v, default = getattr(cfg, name), getattr(defaults, name)
        if is_dataclass(v):
            _check_kinds(v, f"{prefix}{name}.")
            continue
        if isinstance(v, bool) or isinstance(default, bool):
            ok = type(v) is type(default)
        else:
            ok = isinstance(v, (int, float) if isinstance(default, float) else type(default))
        if not ok:
            raise config_error(
                f"{prefix}{name}", f"must be {_KINDS.get(type(default), type(default).__name__)}, got {v!r}"
            )


def algo_class(algo: str):
    """The stable-baselines3 class of ``algo`` ("ppo" or "sac")."""
    from stable_baselines3 import PPO, SAC

    return {"ppo": PPO, "sac": SAC}[algo]


# ``policy_kwargs.activation_fn`` and ``features_extractor_class`` by name (a TOML file cannot
# hold a torch class; the extractors are vl_gym/lab/networks.py's).
ACTIVATIONS = ("tanh", "relu", "elu", "leaky_relu")
EXTRACTORS = ("stations",)


def activation(name: str):
    """The torch module class of an ``ACTIVATIONS`` name."""
    import torch.nn as nn

    return {"tanh": nn.Tanh, "relu": nn.ReLU, "elu": nn.ELU, "leaky_relu": nn.LeakyReLU}[name]


def _check_kwargs(key: str, kwargs: dict[str, Any], fn, set_by_run: dict[str, str]) -> None:
    """``ConfigError`` naming the first of ``kwargs`` that ``fn`` does not take, that the run sets
    itself (``set_by_run``: name to what it is set to) or that is a string for a number."""
    params = inspect.signature(fn).parameters
    valid = sorted(p for p in params if p not in set_by_run and not p.startswith("_"))
    for k, v in kwargs.items():
        if k in set_by_run:
            raise config_error(f"{key}.{k}", f"set by the training run ({set_by_run[k]}), not here")
        if k not in valid:
            raise config_error(f"{key}.{k}", f"not an argument of {fn.__name__}; expected one of {valid}")
        default = params[k].default
        if isinstance(v, str) and isinstance(default, (int, float)) and not isinstance(default, bool):
            raise config_error(f"{key}.{k}", f"must be a number, got {v!r}")


def _check_algo_kwargs(algo: str, kwargs: dict[str, Any]) -> None:
    """``algo_kwargs`` (and its ``policy_kwargs``) against the signatures of the SB3 algorithm
    (and of its MlpPolicy), before any training; only imports SB3 if there are any."""
    if not kwargs:
        return
    cls = algo_class(algo)
    _check_kwargs(
        "algo_kwargs",
        kwargs,
        cls,
        {
            "policy": "'MlpPolicy'",
            "env": "the gallery envs",
            "seed": "the top-level seed",
            "device": "the top-level device",
            "verbose": "0",
            "tensorboard_log": "<run>/tb",
        },
    )
    policy_kwargs = kwargs.get("policy_kwargs") or {}
    if not isinstance(policy_kwargs, dict):
        raise config_error("algo_kwargs.policy_kwargs", f"must be a table, got {policy_kwargs!r}")
    spaces = {"observation_space": "the env's", "action_space": "the env's", "lr_schedule": "from learning_rate"}
    _check_kwargs("algo_kwargs.policy_kwargs", policy_kwargs, cls.policy_aliases["MlpPolicy"], spaces)
    fn = policy_kwargs.get("activation_fn", "tanh")
    if fn not in ACTIVATIONS:
        raise config_error("algo_kwargs.policy_kwargs.activation_fn", f"must be one of {ACTIVATIONS}, got {fn!r}")
    key = "algo_kwargs.policy_kwargs.features_extractor"
    extractor = policy_kwargs.get("features_extractor_class")
    if extractor is not None and extractor not in EXTRACTORS:
        raise config_error(f"{key}_class", f"must be one of {EXTRACTORS}, got {extractor!r}")
    extra = policy_kwargs.get("features_extractor_kwargs")
    if extra is not None:
        if extractor is None:
            raise config_error(f"{key}_kwargs", "needs features_extractor_class")
        if not isinstance(extra, dict) or set(extra) - {"hidden", "layers", "activation"}:
            raise config_error(f"{key}_kwargs", f"must be a table of `hidden`, `layers`, `activation`, got {extra!r}")
        if extra.get("activation", "tanh") not in ACTIVATIONS:
            raise config_error(f"{key}_kwargs.activation", f"must be one of {ACTIVATIONS}, got {extra['activation']!r}")
        for name, most in (("hidden", 1024), ("layers", 4)):
            v = extra.get(name, 1)
            if isinstance(v, bool) or not isinstance(v, int) or not 1 <= v <= most:
                raise config_error(f"{key}_kwargs.{name}", f"must be an integer in [1, {most}], got {v!r}")


def check_device(device: str, here: bool = False) -> None:
    """``ConfigError`` naming ``device`` unless it is "auto" (SB3: CUDA if there is one) or a CPU,
    CUDA or MPS torch device; with ``here``, also unless this machine has it."""
    if device in ("cpu", "auto"):
        return  # (without importing torch)
    import torch as th

    try:
        dev = th.device(device)
    except RuntimeError:
        dev = None
    if dev is None or dev.type not in ("cpu", "cuda", "mps"):
        raise config_error("device", f"must be 'cpu', 'cuda', 'cuda:N', 'mps' or 'auto', got {device!r}")
    count = {"cpu": 1, "cuda": th.cuda.device_count(), "mps": int(th.backends.mps.is_available())}[dev.type]
    if here and (dev.index or 0) >= count:  # SB3 would fall back to the CPU, silently
        raise config_error("device", f"{device!r} is not available on this machine; use 'cpu' or 'auto'")


def run_gallery(cfg: TrainConfig) -> dict[str, Any]:
    """The run's gallery config, as the env resolves it."""
    return build_env_config(None, **cfg.env)["gallery"]


def load_train_config(path: str | os.PathLike | None, **overrides: Any) -> TrainConfig:
    """A training config: defaults, then the TOML/JSON file, then ``overrides`` (``None`` ones
    ignored); ``normalize`` and ``eval`` tables merge over what is there, other keys replace it.
    A ``ConfigError`` (a ``ValueError``) naming the dotted key (``eval.n_galleries``,
    ``algo_kwargs.n_steps``) if one is unknown or a value is of the wrong kind or out of range."""
    cfg = TrainConfig()
    for source in (read_config_file(path) if path is not None else {}, overrides):
        for k, v in source.items():
            if v is None:
                continue
            if k not in _names(TrainConfig):
                raise config_error(k, f"unknown training key; expected one of {sorted(_names(TrainConfig))}")
            current = getattr(cfg, k)
            if (is_dataclass(current) or isinstance(current, dict)) and not isinstance(v, (dict, type(current))):
                raise config_error(k, f"must be a table, got {v!r}")
            if is_dataclass(current) and not isinstance(v, type(current)):
                unknown = sorted(set(v) - set(_names(current)))
                if unknown:
                    raise config_error(f"{k}.{unknown[0]}", f"unknown key; expected one of {sorted(_names(current))}")
                v = replace(current, **v)
            setattr(cfg, k, v)
    if cfg.algo not in ALGOS:
        raise config_error("algo", f"must be one of {ALGOS}, got {cfg.algo!r}")
    cfg.imitation.validate()
    gallery = run_gallery(cfg)
    cfg.curriculum.validate(gallery)
    if cfg.imitation.mutant_share and gallery["kind"] not in ("random", "pool"):
        why = f"mutates the generator's galleries: needs random ones, not {gallery['kind']!r}"
        raise config_error("imitation.mutant_share", why)
    if cfg.imitation.iterations and cfg.algo != "ppo":
        raise config_error("imitation", f"needs algo = 'ppo' (a Gaussian policy to fit), got {cfg.algo!r}")
    if not isinstance(cfg.num_envs, int) or cfg.num_envs < 1:
        raise config_error("num_envs", f"must be a positive integer, got {cfg.num_envs!r}")
    # With imitation, RL may be skipped (0 steps); without, it is the whole run.
    least = 0 if cfg.imitation.iterations else 1
    if not isinstance(cfg.total_timesteps, int) or cfg.total_timesteps < least:
        raise config_error("total_timesteps", f"must be an integer >= {least}, got {cfg.total_timesteps!r}")
    for key, v in (("eval.n_galleries", cfg.eval.n_galleries), ("eval.freq_steps", cfg.eval.freq_steps)):
        if not isinstance(v, int) or v < 1:
            raise config_error(key, f"must be a positive integer, got {v!r}")
    if not isinstance(cfg.checkpoint_freq_steps, int) or cfg.checkpoint_freq_steps < 1:
        raise config_error("checkpoint_freq_steps", f"must be a positive integer, got {cfg.checkpoint_freq_steps!r}")
    _check_kinds(cfg)  # every other value (the checks above name their ranges too)
    if not 0 <= cfg.seed < 2**32:  # numpy's, so SB3's
        raise config_error("seed", f"must be in [0, 2**32 - 1], got {cfg.seed}")
    if cfg.eval.seed < 0:  # a SeedSequence's entropy
        raise config_error("eval.seed", f"must be a non-negative integer, got {cfg.eval.seed}")
    check_device(cfg.device)  # whether this machine has it: in train, which runs where the training does
    _check_algo_kwargs(cfg.algo, cfg.algo_kwargs)
    return cfg
