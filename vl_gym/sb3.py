"""A native stable-baselines3 ``VecEnv`` over the Rust batch (no subprocesses).

SB3 cannot take a gymnasium ``VectorEnv``; this adapter speaks SB3's protocol directly:
same-step autoreset, ``terminal_observation`` and ``TimeLimit.truncated`` in the info of an
ended episode, float32 rewards, and ``seed()``/``set_options()`` applied at the next reset.
It works with ``VecNormalize``, ``VecMonitor`` and ``EvalCallback``.
"""

from __future__ import annotations

import threading
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import VecEnv

from . import _core
from .config import build_env_config, config_error
from .envs import (
    INFO_KEYS,
    RENDER_SIZE,
    RENDER_SPAN_M,
    NativeBatch,
    check_action,
    check_options,
    check_render_mode,
    count,
    env_spec,
    gallery_json,
    render_fps,
    render_size,
    seed_list,
    spec_spaces,
    whole,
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
    ``fixed_seed[i]``) at every reset: a fixed set of galleries, e.g. for evaluation.
    ``render_width`` and ``render_height`` size the frames (pixels, 480 x 288 by default)."""

    def __init__(
        self,
        num_envs: int,
        num_threads: int = 0,
        config=None,
        render_mode: str | None = None,
        fixed_seed: int | Sequence[int] | None = None,
        render_width: int = RENDER_SIZE[0],
        render_height: int = RENDER_SIZE[1],
        **kwargs,
    ):
        num_envs = count(num_envs, "num_envs", 1)
        check_render_mode(render_mode, ["rgb_array"])
        self.render_size = (render_size(render_width, "render_width"), render_size(render_height, "render_height"))
        self._lock = threading.RLock()
        # Attributes set on some sub-envs by set_attr (what DummyVecEnv's envs would hold), by index.
        self._attrs: dict[int, dict[str, Any]] = {}
        self.config = build_env_config(config, **kwargs)
        # First, so that the memory budget refuses a batch too large (naming num_envs) before
        # anything is allocated per env, here or in VecEnv.__init__.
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
        self.metadata["render_fps"] = render_fps(self.interface)  # VecVideoRecorder's frame rate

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
        self._batch.reset(seeds, None, self._one_gallery(self._options))
        self.reset_infos = [{} for _ in range(self.num_envs)]
        self._reset_seeds()
        self._reset_options()
        return self._batch.obs.copy()

    def seed(self, seed: int | Sequence[int] | None = None) -> Sequence[int | None]:
        """SB3's: env i is seeded with ``seed + i`` at the next reset (from a random ``seed`` if None);
        or, given a list, with ``seed[i]`` (e.g. independent streams, see :mod:`vl_gym.lab.seeds`).
        Anything else is a ``ConfigError`` naming ``seed``, and changes nothing."""
        if isinstance(seed, (list, tuple, np.ndarray)):
            self._seeds = seed_list(seed, self.num_envs)
            return list(self._seeds)
        if seed is not None:
            seed_list(seed, self.num_envs)  # an integer whose seed + i all fit, or ConfigError
        return super().seed(seed)

    def _one_gallery(self, options: list[dict]) -> str | None:
        """The one ``gallery`` option of every env's ``options`` as JSON (None without one), or a
        ``ConfigError`` naming ``options["gallery"]`` if the envs' differ: a reset of the batch
        takes one gallery for all (``set_gallery`` sets what later resets draw from)."""
        galleries = [gallery_json(o) for o in options]
        for i, g in enumerate(galleries):
            if g != galleries[0]:
                raise config_error(
                    'options["gallery"]',
                    f"env {i}'s differs from env 0's; set_options() takes one gallery for every env "
                    "(a dict, or a list of equal ones)",
                )
        return galleries[0] if galleries else None

    def set_options(self, options: list[dict] | dict | None = None) -> None:
        """Options for the next reset (``{"gallery": ...}``, one for every env); an unknown key, or
        galleries that differ between envs, are a ``ConfigError`` now, and change nothing."""
        for o in options if isinstance(options, list) else [options]:
            check_options(o, ("gallery",))
        if isinstance(options, list):
            if len(options) != self.num_envs:
                raise config_error("options", f"list has {len(options)} entries, expected num_envs={self.num_envs}")
            self._one_gallery(options)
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

    def _index(self, index: Any, where: str = "index") -> int:
        """A sub-env's index, or ``ConfigError`` naming ``where``."""
        if isinstance(index, bool) or not isinstance(index, (int, np.integer)) or not 0 <= index < self.num_envs:
            raise config_error(where, f"must be an integer in [0, {self.num_envs - 1}], got {index!r}")
        return int(index)

    def _indices(self, indices) -> Iterable[int]:
        if indices is None:
            return range(self.num_envs)
        if isinstance(indices, (int, np.integer)) and not isinstance(indices, bool):
            return [self._index(indices, "indices")]
        if not isinstance(indices, (list, tuple, range, np.ndarray)):
            raise config_error("indices", f"must be None, an index or a list of them, got {indices!r}")
        return [self._index(i, "indices") for i in indices]

    def get_attr(self, attr_name: str, indices=None) -> list[Any]:
        """What each sub-env holds: its own ``course`` and ``state``, what ``set_attr`` gave it,
        else the adapter's attribute (shared by all)."""
        if attr_name in ("course", "state"):
            return [getattr(self._core, attr_name)(i) for i in self._indices(indices)]
        # Works before VecEnv.__init__ (which asks for "render_mode").
        attrs = self.__dict__.get("_attrs", {})
        return [
            attrs[i][attr_name] if attr_name in attrs.get(i, {}) else getattr(self, attr_name)
            for i in self._indices(indices)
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
            self._attrs.setdefault(i, {})[attr_name] = value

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
        """Sub-env ``i``'s (render_height, render_width, 3) frame, as GalleryEnv.render(); None
        without a render mode."""
        return None if self.render_mode is None else self._core.render(i, *self.render_size, RENDER_SPAN_M)

    def course(self, index: int = 0) -> dict[str, Any]:
        """Sub-env ``index``'s current walls, centre line, start and exit."""
        return self._core.course(self._index(index))

    def state(self, index: int = 0) -> dict[str, Any]:
        """Sub-env ``index``'s agent positions, placeholders and joint angles."""
        return self._core.state(self._index(index))

    def set_gallery(self, gallery: Any = None) -> None:
        """From now on, resets without a gallery option (autoresets included) draw from
        ``gallery`` (``None``: the config's again); e.g. for a curriculum. A bad gallery raises
        ``ConfigError`` and changes nothing."""
        self._batch.set_gallery(gallery)


_ADAPTER_KEYS = ("num_threads", "fixed_seed")


def make_vec_env(
    env_id: str = "vl_gym/Gallery-v0",
    n_envs: int = 1,
    seed: int | Sequence[int] | None = None,
    start_index: int = 0,
    monitor_dir: str | None = None,
    wrapper_class: Any = None,
    env_kwargs: dict[str, Any] | None = None,
    vec_env_cls: Any = None,
    vec_env_kwargs: dict[str, Any] | None = None,
    monitor_kwargs: dict[str, Any] | None = None,
    wrapper_kwargs: dict[str, Any] | None = None,
    **old_style: Any,
) -> GallerySB3VecEnv:
    """A stable-baselines3 ``VecEnv`` of ``n_envs`` envs of ``env_id``, taking SB3's
    ``make_vec_env(env_id, n_envs, seed, start_index, ..., env_kwargs, ..., vec_env_kwargs)``
    arguments, stepped natively (one :class:`GallerySB3VecEnv`, no sub-env objects).

    ``env_id`` is a registered vl_gym id (``vl_gym/Gallery-v0``, ``vl_gym/Gallery3Link-v0``);
    ``env_kwargs`` are what ``gym.make(env_id, **env_kwargs)`` takes (env config keys,
    ``render_mode``, ``render_width``, ``render_height``); ``vec_env_kwargs`` the adapter's own
    (``num_threads``, ``fixed_seed``). ``seed`` seeds env i with ``seed + start_index + i`` (or, a
    list, ``seed[i]``) at the first reset. What a native batch has no use for (``monitor_dir``,
    ``wrapper_class``, ``vec_env_cls`` and their kwargs) is refused by name: wrap the result
    instead, e.g. in ``VecMonitor``. The call of earlier versions,
    ``make_vec_env(num_envs, num_threads=..., seed=..., **config)``, is a ``ConfigError`` that
    spells it in these arguments."""
    if isinstance(env_id, (int, np.integer)) or old_style:
        config = {k: v for k, v in old_style.items() if k not in ("num_envs", *_ADAPTER_KEYS)}
        adapter = {k: v for k, v in old_style.items() if k in _ADAPTER_KEYS}
        n = old_style.get("num_envs", env_id if isinstance(env_id, (int, np.integer)) else n_envs)
        key = "env_id" if isinstance(env_id, (int, np.integer)) else ", ".join(sorted(old_style))
        raise config_error(
            key,
            "make_vec_env takes SB3's arguments, make_vec_env(env_id, n_envs, seed=..., env_kwargs=..., "
            f"vec_env_kwargs=...): here make_vec_env('vl_gym/Gallery-v0', n_envs={n!r}, seed={seed!r}, "
            f"env_kwargs={config!r}, vec_env_kwargs={adapter!r})",
        )
    for name, value in (
        ("monitor_dir", monitor_dir),
        ("wrapper_class", wrapper_class),
        ("vec_env_cls", vec_env_cls),
        ("monitor_kwargs", monitor_kwargs),
        ("wrapper_kwargs", wrapper_kwargs),
    ):
        if value is not None:
            raise config_error(
                name,
                "a native batch has no sub-env objects to wrap or vectorise: wrap the VecEnv it returns "
                "instead (e.g. VecMonitor(make_vec_env(...), filename=...))",
            )
    import gymnasium as gym

    ours = sorted(k for k, v in gym.registry.items() if v.entry_point == "vl_gym.envs:GalleryEnv")
    if not isinstance(env_id, str) or env_id not in ours:
        raise config_error("env_id", f"must be one of vl_gym's env ids {ours}, got {env_id!r}")
    for name, value in (("env_kwargs", env_kwargs), ("vec_env_kwargs", vec_env_kwargs)):
        if value is not None and not isinstance(value, Mapping):
            raise config_error(name, f"must be a dict or None, got {type(value).__name__}")
    if isinstance(start_index, bool) or not isinstance(start_index, (int, np.integer)) or start_index < 0:
        raise config_error("start_index", f"must be an integer >= 0, got {start_index!r}")
    if start_index and seed is not None and not isinstance(seed, (int, np.integer)):
        raise config_error("start_index", "offsets an integer seed; with a list of seeds, leave it 0")
    adapter = dict(vec_env_kwargs or {})
    unknown = sorted(map(str, set(adapter) - set(_ADAPTER_KEYS)))
    if unknown:
        raise config_error("vec_env_kwargs", f"unknown keys {unknown}; expected 'num_threads' and/or 'fixed_seed'")
    env = GallerySB3VecEnv(n_envs, **adapter, **{**gym.spec(env_id).kwargs, **dict(env_kwargs or {})})
    if seed is not None:
        env.seed(whole(seed, "seed") + int(start_index) if isinstance(seed, (int, np.integer)) else seed)
    return env
