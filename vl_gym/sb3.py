"""A native stable-baselines3 ``VecEnv`` over the Rust batch (no subprocesses).

SB3 cannot take a gymnasium ``VectorEnv``; this adapter speaks SB3's protocol directly:
same-step autoreset, ``terminal_observation`` and ``TimeLimit.truncated`` in the info of an
ended episode, float32 rewards, and ``seed()``/``set_options()`` applied at the next reset.
It works with ``VecNormalize``, ``VecMonitor`` and ``EvalCallback``.
"""

from __future__ import annotations

import threading
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import VecEnv

from . import _core
from .config import build_env_config
from .envs import (
    INFO_KEYS,
    RENDER_SIZE,
    RENDER_SPAN_M,
    GalleryEnv,
    NativeBatch,
    check_action,
    check_options,
    count,
    env_spec,
    gallery_json,
    seed_list,
    spec_spaces,
)

_EPISODE_KEYS = (
    "success",
    "collisions",
    "min_clearance",
    "tracking_error",
    "coverage",
    "progress",
    "bits_broadcast",
    "time",
)


class GallerySB3VecEnv(VecEnv):
    """``num_envs`` gallery episodes stepped in Rust. Keyword arguments are env config keys
    (see :mod:`vl_gym.config`); ``num_threads`` sets the threads stepping the batch, the calling thread
    included (0: one per core).

    Per-step infos hold only what SB3 needs (``TimeLimit.truncated`` in every one, as
    DummyVecEnv's); the full info of the last step is
    ``self.last_info`` (one array per key of ``INFO_KEYS``). An ended episode's info also
    carries ``is_success`` and its final ``success``, ``collisions``, ``min_clearance``,
    ``progress``, ``time`` etc. ``fixed_seed`` reseeds env i with ``fixed_seed + i`` (or, a list,
    ``fixed_seed[i]``) at every reset: a fixed set of galleries, e.g. for evaluation."""

    def __init__(
        self,
        num_envs: int,
        num_threads: int = 0,
        config=None,
        render_mode: str | None = None,
        fixed_seed: int | Sequence[int] | None = None,
        **kwargs,
    ):
        num_envs = count(num_envs, "num_envs", 1)
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be 'rgb_array' or None, got {render_mode!r}")
        self._lock = threading.RLock()
        # Attributes set on some sub-envs by set_attr (what DummyVecEnv's envs would hold).
        self._attrs: list[dict[str, Any]] = [{} for _ in range(int(num_envs))]
        self.config = build_env_config(config, **kwargs)
        self._batch = NativeBatch(self.config, num_envs, num_threads, "same_step")
        self._core = self._batch.core
        self.render_mode = render_mode
        self.interface = env_spec(self.config)
        obs_space, act_space = spec_spaces(self.interface)
        self._actions: np.ndarray | None = None
        self._key = {k: j for j, k in enumerate(INFO_KEYS)}
        if fixed_seed is not None:
            seed_list(fixed_seed, num_envs, "fixed_seed")  # a bad one fails here, not at the first reset
        self.fixed_seed = fixed_seed
        super().__init__(int(num_envs), obs_space, act_space)
        self.metadata["render_fps"] = GalleryEnv.metadata["render_fps"]  # VecVideoRecorder's frame rate

    @property
    def core(self) -> _core.VecEnv:
        """The native batch this adapter steps (``vl_gym._core.VecEnv``), for what only the core
        offers (e.g. ``core.corridor(index, step_m)``); calling it bypasses the adapter's checks and lock."""
        return self._core

    @property
    def batch(self) -> NativeBatch:
        """The native batch with its output buffers: ``batch.step(actions)`` steps it without the
        adapter's checks (e.g. to time the core alone), writing into ``batch.obs``, ``batch.rewards``, ..."""
        return self._batch

    @property
    def last_info(self) -> dict[str, np.ndarray]:
        """The info of the last step or reset, one array [num_envs] per key of ``INFO_KEYS``."""
        return {k: self._batch.info[:, j].copy() for j, k in enumerate(INFO_KEYS)}

    def reset(self) -> np.ndarray:
        with self._lock:
            return self._reset()

    def _reset(self) -> np.ndarray:
        if self.fixed_seed is not None:
            self._seeds = seed_list(self.fixed_seed, self.num_envs, "fixed_seed")
        seeds = seed_list(self._seeds, self.num_envs)
        gallery = {gallery_json(o) for o in self._options}
        if len(gallery) > 1:
            raise ValueError("set_options() with different galleries per env is not supported; give one for all")
        self._batch.reset(seeds, None, gallery.pop())
        self.reset_infos = [{} for _ in range(self.num_envs)]
        self._reset_seeds()
        self._reset_options()
        return self._batch.obs.copy()

    def seed(self, seed: int | Sequence[int] | None = None) -> Sequence[int | None]:
        """SB3's: env i is seeded with ``seed + i`` at the next reset (from a random ``seed`` if None);
        or, given a list, with ``seed[i]`` (e.g. independent streams, see :mod:`vl_gym.lab.seeds`)."""
        if isinstance(seed, (list, tuple, np.ndarray)):
            self._seeds = seed_list(seed, self.num_envs)
            return list(self._seeds)
        return super().seed(seed)

    def set_options(self, options: list[dict] | dict | None = None) -> None:
        """Options for the next reset (``{"gallery": ...}``); an unknown key is a ValueError now."""
        for o in options if isinstance(options, list) else [options]:
            check_options(o, ("gallery",))
        super().set_options(options)

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = check_action(actions, (self.num_envs, *self.action_space.shape))

    def step_wait(self):
        if self._actions is None:
            raise RuntimeError("step_wait() called without step_async()")
        bt = self._batch
        bt.step(self._actions)
        self._actions = None
        dones = bt.terminated | bt.truncated
        # Every step's info has TimeLimit.truncated, as DummyVecEnv's do.
        infos: list[dict[str, Any]] = [{"TimeLimit.truncated": False} for _ in range(self.num_envs)]
        for i in np.flatnonzero(dones):
            info = {k: float(bt.final_info[i, self._key[k]]) for k in _EPISODE_KEYS}
            info["is_success"] = bool(info["success"])
            info["terminal_observation"] = bt.final_obs[i].copy()
            info["TimeLimit.truncated"] = bool(bt.truncated[i] and not bt.terminated[i])
            infos[i] = info
        return bt.obs.copy(), bt.rewards.astype(np.float32), dones, infos

    def close(self) -> None:
        pass

    def _indices(self, indices) -> Iterable[int]:
        if indices is None:
            return range(self.num_envs)
        if isinstance(indices, (int, np.integer)):
            return [int(indices)]
        return [int(i) for i in indices]

    def get_attr(self, attr_name: str, indices=None) -> list[Any]:
        """What each sub-env holds: its own ``course`` and ``state``, what ``set_attr`` gave it,
        else the adapter's attribute (shared by all)."""
        if attr_name in ("course", "state"):
            return [getattr(self._core, attr_name)(i) for i in self._indices(indices)]
        # Works before VecEnv.__init__ (which asks for "render_mode").
        attrs = self.__dict__.get("_attrs", [{}] * self.num_envs if hasattr(self, "num_envs") else [])
        return [
            attrs[i][attr_name] if attr_name in attrs[i] else getattr(self, attr_name) for i in self._indices(indices)
        ]

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        """Sets ``attr_name`` on the sub-envs in ``indices``; the adapter's own settings apply to
        every sub-env, so those can be set only for all."""
        if attr_name in ("config", "render_mode", "course", "state"):
            raise AttributeError(f"{attr_name} is fixed at construction; build a new env")
        if hasattr(type(self), attr_name) or attr_name in self.__dict__:
            if indices is not None and sorted(set(self._indices(indices))) != list(range(self.num_envs)):
                raise AttributeError(f"{attr_name} is shared by every sub-env; set it for all (indices=None)")
            setattr(self, attr_name, value)
            return
        for i in self._indices(indices):
            self._attrs[i][attr_name] = value

    def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs) -> list[Any]:
        """``render`` answers for each sub-env (its frame); other methods are the adapter's,
        called once per index."""
        if method_name == "render":
            return [self._frame(i) for i in self._indices(indices)]
        method = getattr(self, method_name)
        return [method(*method_args, **method_kwargs) for _ in self._indices(indices)]

    def step(self, actions: np.ndarray):
        # Two threads sharing this env take turns: a step's results are read from buffers the
        # next step overwrites.
        with self._lock:
            return super().step(actions)

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        return [False for _ in self._indices(indices)]

    def get_images(self) -> Sequence[np.ndarray | None]:
        return [self._frame(i) for i in range(self.num_envs)]

    def _frame(self, i: int) -> np.ndarray | None:
        """Sub-env ``i``'s (288, 480, 3) frame, as GalleryEnv.render(); None without a render mode."""
        return None if self.render_mode is None else self._core.render(i, *RENDER_SIZE, RENDER_SPAN_M)

    def course(self, index: int = 0) -> dict[str, Any]:
        """Sub-env ``index``'s current walls, centre line, start and exit."""
        return self._core.course(index)

    def state(self, index: int = 0) -> dict[str, Any]:
        """Sub-env ``index``'s agent positions, placeholders and joint angles."""
        return self._core.state(index)

    def set_gallery(self, gallery: Any = None) -> None:
        """From now on, resets without a gallery option (autoresets included) draw from
        ``gallery`` (``None``: the config's again); e.g. for a curriculum. A bad gallery raises
        ``ConfigError`` and changes nothing."""
        self._batch.set_gallery(gallery)


def make_vec_env(
    num_envs: int = 8, num_threads: int = 0, seed: int | Sequence[int] | None = None, **kwargs
) -> GallerySB3VecEnv:
    """A stable-baselines3 ``VecEnv`` of ``num_envs`` gallery envs; kwargs are env config keys.

    ``seed`` seeds env i with ``seed + i`` (or, a list, ``seed[i]``) at the first reset."""
    env = GallerySB3VecEnv(num_envs, num_threads=num_threads, **kwargs)
    if seed is not None:
        env.seed(seed)
    return env
