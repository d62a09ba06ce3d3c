"""Gymnasium facades over the Rust gallery environment (no physics here).

The task: 9 agents in a virtual linkage (2 links by default; ``linkage="3link"`` for 3) must
pass an obstacle gallery. The policy schedules what the paper's Eqs. 13-15 hard-code.

- **Step**: the action is held for ``frame_skip`` simulator steps (default 10 x 0.01 s).
- **Action** (float32 in [-1, 1]): forward speed (-1 -> ``limits.min_speed_mps``, +1 ->
  ``limits.max_speed_mps``, default 0..0.4 m/s), lateral speed (+-0.2 m/s), heading rate
  (+-45 deg/s), and one rate per joint angle (+-40 deg/s), integrated into the reference. The
  reference's velocity is limited as a vector: forward and lateral speed together never exceed
  ``limits.max_speed_mps`` (both are scaled down alike), so crabbing is no faster than flying
  straight, and start-to-exit length over that speed is a bound on the time to exit;
  joint angles clamp to [theta_min (60 deg), 180 deg]. The heading is the direction of travel
  (the arrow's tip points along it); the attitude follows Eq. 14, psi = h + pi - theta_1/2.
- **Observation** (float32): see ``env.observation_names`` -- metres to the exit, lateral offset,
  heading error, commanded and measured joint angles, fitted-vs-commanded pose error, max
  tracking error, left/right wall distances at stations ahead of and behind the tip, episode
  time and the previous action.
- **Reward**: progress along the centre line, coverage (formation width across the centre line
  times the progress made: the area swept, the paper's reason to fly in line when there is
  room), penalties for collisions, near misses (clearance below 3 cm), tracking error and
  action changes, and a success bonus once every
  agent is past the exit; each term is in ``info`` as ``reward_*``.
- **End**: success (terminated), a collision (terminated unless
  ``terminate_on_collision=False``), the time limit (truncated): ``time_per_metre_s`` (10 s)
  per metre from start to exit, or a fixed ``max_episode_steps``.
  Collisions and clearance are checked at the end of each env step; ``info["min_clearance"]``
  reads clearances up to 0.2 m minus the agent radius (0.17 m by default).
- **Galleries**: ``gallery="random"`` (default, a new seeded gallery each episode, see
  ``difficulty``), ``"pool:N"`` (N random galleries built once, one drawn per episode: resets
  build nothing, for large batches), ``"paper"``, ``"suite:NAME"`` or explicit walls;
  ``reset(options={"gallery": ...})`` replaces
  it for one episode. Vertices are kept to f32 precision.
"""

from __future__ import annotations

import functools
import inspect
import json
import math
import threading
from collections.abc import Mapping
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from . import _core
from .config import build_env_config, config_error, gallery_config, to_json

INFO_KEYS: list[str] = list(_core.INFO_KEYS)
RENDER_SIZE = (480, 288)
"""A frame's default (width, height) in pixels (``render_width``, ``render_height``)."""
RENDER_SPAN_M = 4.0
"""The metres a frame shows across its width."""
MAX_RENDER_PX = 4096
"""The widest and tallest frame the core draws (pixels)."""
HUMAN_TILES = 16
"""The most sub-envs a vector env's ``human`` window shows (the first ones, in a grid)."""


def env_spec(config: dict[str, Any]) -> dict[str, Any]:
    """The env's interface for a full config (see ``_core.env_spec``): observation, action
    and info entries with names, units, bounds and dtypes, and the task's constants."""
    return _core.env_spec(to_json(config))


def spec_spaces(spec: dict[str, Any]) -> tuple[spaces.Box, spaces.Box]:
    """(observation space, action space) of one env of the interface ``spec`` (see :func:`env_spec`):
    float32 boxes, the observation's bounds from the spec, actions in [-1, 1]."""
    lo = np.array([v["low"] for v in spec["observation"]], np.float32)
    hi = np.array([v["high"] for v in spec["observation"]], np.float32)
    act = spaces.Box(-1.0, 1.0, (len(spec["action"]),), dtype=np.float32)
    return spaces.Box(lo, hi, dtype=np.float32), act


def _info_types(spec: dict[str, Any]) -> list[tuple[str, np.dtype]]:
    """(key, dtype) of every info entry, in the order the core writes them."""
    return [(name, np.dtype(dtype)) for name, dtype, _, _ in spec["info"]]


def check_action(action: Any, shape: tuple[int, ...]) -> np.ndarray:
    """Float32, C-contiguous copy of a valid action, or ValueError saying what is wrong."""
    a = np.asarray(action)
    if a.dtype == np.float32 and a.shape == shape:
        # The common case, cheaply (a single env's numpy calls cost more than its step): the
        # core clips float32 actions to [-1, 1] itself.
        flat = a.ravel()
        finite = all(map(math.isfinite, flat.tolist())) if flat.size <= 64 else bool(np.isfinite(flat).all())
        if finite:
            return np.array(a, order="C")
    if a.dtype.kind != "f":
        raise ValueError(f"action dtype must be floating point, got {a.dtype}")
    if a.shape != shape:
        raise ValueError(f"action shape must be {shape}, got {a.shape}")
    if not np.all(np.isfinite(a)):
        bad = np.argwhere(~np.isfinite(a))[0].tolist()
        raise ValueError(f"action{bad} is {a[tuple(bad)]}: actions must be finite")
    # The core clips to [-1, 1]; clipping first keeps a finite float64 beyond float32's range finite.
    return np.ascontiguousarray(np.clip(a, -1.0, 1.0), dtype=np.float32)


def check_options(options: dict[str, Any] | None, allowed: tuple[str, ...]) -> None:
    """``ConfigError`` naming ``options`` unless it is None or a dict of keys in ``allowed``."""
    if options is not None and not isinstance(options, Mapping):
        raise config_error("options", f"must be a dict or None, got {type(options).__name__}")
    unknown = sorted(map(str, set(options or {}) - set(allowed)))
    if unknown:
        expected = " and/or ".join(map(repr, allowed))
        raise config_error("options", f"unknown reset options {unknown}; expected {expected}")


def serialised(method):
    """``method`` run holding ``self._lock``: a step's results are read from buffers the next
    step overwrites, so two threads sharing an env take turns."""

    @functools.wraps(method)
    def locked(self, *args, **kwargs):
        with self._lock:
            return method(self, *args, **kwargs)

    return locked


def gallery_json(options: dict[str, Any] | None) -> str | None:
    """The ``"gallery"`` reset option as JSON text for the core, or ``None`` without one; a bad
    gallery is a ``ConfigError`` naming its key."""
    if options and options.get("gallery") is not None:
        return to_json(gallery_config(options["gallery"]), "gallery")
    return None


def whole(x: Any, where: str) -> int:
    """A seed as the core takes it, or ``ConfigError`` naming ``where``."""
    if isinstance(x, bool) or not isinstance(x, (int, np.integer)) or not 0 <= int(x) < 2**64:
        raise config_error(where, f"must be an integer in [0, 2**64 - 1] or None, got {x!r}")
    return int(x)


def count(x: Any, where: str, least: int) -> int:
    """A count (``num_envs``, ``num_threads``) of at least ``least``, or ``ConfigError`` naming
    ``where``; how many the memory budget allows, the core says."""
    if isinstance(x, bool) or not isinstance(x, (int, np.integer)) or not least <= int(x) < 2**63:
        raise config_error(where, f"must be an integer in [{least}, 2**63 - 1], got {x!r}")
    return int(x)


def render_size(x: Any, where: str) -> int:
    """A frame's width or height (``render_width``, ``render_height``) in pixels, or ``ConfigError``
    naming ``where``."""
    if isinstance(x, bool) or not isinstance(x, (int, np.integer)) or not 1 <= int(x) <= MAX_RENDER_PX:
        raise config_error(where, f"must be a whole number of pixels in [1, {MAX_RENDER_PX}], got {x!r}")
    return int(x)


def check_render_mode(render_mode: Any, modes: list[str]) -> str | None:
    """``render_mode`` if it is one of ``modes`` or None, else ``ConfigError`` naming it."""
    if render_mode is not None and not (isinstance(render_mode, str) and render_mode in modes):
        raise config_error("render_mode", f"must be one of {modes} or None, got {render_mode!r}")
    return render_mode


def render_fps(interface: dict[str, Any]) -> float:
    """Frames per second of a video that plays an env of ``interface`` (see :func:`env_spec`) in
    real time: one frame per env step of ``frame_skip * dt`` seconds."""
    return 1.0 / interface["env_step_s"]


def tile(frames: list[np.ndarray]) -> np.ndarray:
    """Frames of one size in a grid, row by row, with as many columns as rows or one more; the
    cells past the last frame are black."""
    n = len(frames)
    cols = math.ceil(math.sqrt(n))
    rows = math.ceil(n / cols)
    h, w, c = frames[0].shape
    out = np.zeros((rows * h, cols * w, c), np.uint8)
    for i, frame in enumerate(frames):
        r, q = divmod(i, cols)
        out[r * h : (r + 1) * h, q * w : (q + 1) * w] = frame
    return out


# gymnasium.make builds the env, then wraps it in TimeLimit(max_episode_steps) without passing the
# limit on (its EnvSpec on the env says max_episode_steps=None). Read from make's own frame, the
# limit replaces the env's, so that an episode lasts N steps whatever N.
_MAKE = gym.make.__code__


def limit_from_make(frame: Any) -> int | None:
    """The ``max_episode_steps`` that ``gymnasium.make`` will wrap the env in (its argument, else
    its spec's), when ``frame`` is ``make``'s own; None otherwise, or with no limit (-1)."""
    if frame is None or frame.f_code is not _MAKE:
        return None
    n = frame.f_locals.get("max_episode_steps")
    if n is None:
        n = getattr(frame.f_locals.get("env_spec"), "max_episode_steps", None)
    return int(n) if isinstance(n, (int, np.integer)) and not isinstance(n, bool) and n > 0 else None


def seed_list(seed: Any, n: int, where: str = "seed") -> list[int | None]:
    """Per-sub-env seeds as SyncVectorEnv takes them: None, one int (then ``seed + i``) or one
    entry per sub-env (int or None); anything else is a ``ConfigError`` naming ``where``."""

    if seed is None:
        return [None] * n
    if isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
        first = whole(seed, where)
        whole(first + n - 1, f"{where} + {n - 1} (the last sub-env's)")
        return [first + i for i in range(n)]
    if not isinstance(seed, (list, tuple, np.ndarray)):
        raise config_error(where, f"must be None, an integer or a list of {n} (int or None), got {seed!r}")
    if len(seed) != n:
        raise config_error(where, f"list has {len(seed)} entries, expected num_envs={n}")
    return [None if x is None else whole(x, f"{where}[{i}]") for i, x in enumerate(seed)]


class NativeBatch:
    """A native batch with its preallocated output buffers (shared by the Gymnasium and SB3
    vector facades): the core writes into these numpy arrays in place."""

    def __init__(self, config: dict[str, Any], num_envs: int, num_threads: int, mode: str):
        b = count(num_envs, "num_envs", 1)
        self.core = _core.VecEnv(json.dumps(config), b, count(num_threads, "num_threads", 0), mode)
        od, ni = self.core.observation_dim, len(INFO_KEYS)
        self.obs = np.zeros((b, od), np.float32)
        self.rewards = np.zeros(b, np.float64)
        self.terminated = np.zeros(b, np.bool_)
        self.truncated = np.zeros(b, np.bool_)
        self.info = np.zeros((b, ni), np.float64)
        self.final_obs = np.zeros((b, od), np.float32)
        self.final_info = np.zeros((b, ni), np.float64)
        self.has_final = np.zeros(b, np.bool_)

    def reset(self, seeds: list, mask: np.ndarray | None, gallery_json: str | None) -> None:
        self.core.reset(seeds, self.obs, self.info, mask, gallery_json)

    def reset_one(self, index: int, gallery: Any, seed: int | None = None) -> None:
        """Env ``index`` alone starts an episode on ``gallery`` (any gallery config), seeded
        ``seed`` (None: its own stream goes on); a bad gallery is a ``ConfigError`` and changes nothing."""
        n = len(self.obs)
        seeds = [seed if j == index else None for j in range(n)]
        self.reset(seeds, np.arange(n) == index, to_json(gallery_config(gallery), "gallery"))

    def set_gallery(self, gallery: Any) -> None:
        self.core.set_courses(None if gallery is None else to_json(gallery_config(gallery), "gallery"))

    def step(self, actions: np.ndarray) -> None:
        self.core.step(
            actions,
            self.obs,
            self.rewards,
            self.terminated,
            self.truncated,
            self.info,
            self.final_obs,
            self.final_info,
            self.has_final,
        )


class _Viewer:
    """A matplotlib window for ``render_mode="human"``."""

    def __init__(self):
        import matplotlib.pyplot as plt

        self.plt = plt
        self.fig, self.ax = plt.subplots()
        self.image = None

    def show(self, frame: np.ndarray) -> None:
        if self.image is None:
            self.image = self.ax.imshow(frame)
            self.ax.set_axis_off()
        else:
            self.image.set_data(frame)
        self.plt.pause(0.001)

    def close(self) -> None:
        self.plt.close(self.fig)


class GalleryEnv(gym.Env):
    """One gallery episode (see the module docstring for the task).

    ``GalleryEnv(config=None, render_mode=None, seed=None, render_width=480, render_height=288,
    **kwargs)``: ``config`` is a ``.toml``/``.json`` path or dict; keyword arguments override its
    keys (see :mod:`vl_gym.config`). Bad keys or values raise ``ValueError`` naming the key.
    ``metadata["render_fps"]`` is this env's steps per second, ``1 / (frame_skip * dt)``.
    Made by ``gym.make(id, max_episode_steps=N)``, the env's own limit is N (Gymnasium's
    ``TimeLimit`` and the env's agree, whatever N)."""

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 10}

    def __init__(
        self,
        config=None,
        render_mode: str | None = None,
        seed: int | None = None,
        render_width: int = RENDER_SIZE[0],
        render_height: int = RENDER_SIZE[1],
        **kwargs,
    ):
        check_render_mode(render_mode, self.metadata["render_modes"])
        self.render_size = (render_size(render_width, "render_width"), render_size(render_height, "render_height"))
        limit = limit_from_make(inspect.currentframe().f_back)
        if limit is not None:
            kwargs["max_episode_steps"] = limit
        self.config = build_env_config(config, **kwargs)
        self._lock = threading.RLock()
        self._core = _core.GalleryEnv(json.dumps(self.config), None if seed is None else whole(seed, "seed"))
        self.interface = env_spec(self.config)
        self.observation_space, self.action_space = spec_spaces(self.interface)
        self.observation_names: list[str] = list(self.interface["observation_names"])
        self._info_types = [
            (k, {np.bool_: bool, np.int64: int}.get(t.type, float)) for k, t in _info_types(self.interface)
        ]
        self.render_mode = render_mode
        self.metadata = {**self.metadata, "render_fps": render_fps(self.interface)}
        self._info = np.zeros(len(INFO_KEYS), np.float64)
        self._viewer: _Viewer | None = None
        size = {"render_width": render_width, "render_height": render_height}
        self._init_args = (config, render_mode, seed, {**size, **kwargs})

    def _info_dict(self) -> dict[str, Any]:
        info = {k: cast(v) for (k, cast), v in zip(self._info_types, self._info.tolist())}
        info["is_success"] = info["success"]  # the key SB3's Monitor and EvalCallback and rl-zoo3 read
        return info

    @serialised
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Start an episode; ``options={"gallery": ...}`` sets this episode's gallery."""
        check_options(options, ("gallery",))
        core_seed = None if seed is None else whole(seed, "seed")
        obs = np.empty(self.observation_space.shape, np.float32)
        self._core.reset(obs, self._info, core_seed, gallery_json(options))
        super().reset(seed=core_seed)  # gymnasium's np_random, once the core has accepted the reset
        if self.render_mode == "human":
            self.render()
        return obs, self._info_dict()

    @serialised
    def step(self, action):
        a = check_action(action, self.action_space.shape)
        obs = np.empty(self.observation_space.shape, np.float32)
        reward, terminated, truncated = self._core.step(a, obs, self._info)
        if self.render_mode == "human":
            self.render()
        return obs, reward, terminated, truncated, self._info_dict()

    def render(self):
        """``rgb_array``: a (render_height, render_width, 3) uint8 frame, (288, 480, 3) by default,
        4 m across, following the formation; ``human``: that frame in a window."""
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode='rgb_array' or 'human'")
            return None
        frame = self._core.render(*self.render_size, RENDER_SPAN_M)
        if self.render_mode == "human":
            self._viewer = self._viewer or _Viewer()
            self._viewer.show(frame)
            return None
        return frame

    def close(self):
        if self._viewer is not None:
            self._viewer.close()
            self._viewer = None

    @property
    def course(self) -> dict[str, Any]:
        """This episode's walls, centre line, start and exit arc lengths (m)."""
        return self._core.course()

    @property
    def state(self) -> dict[str, Any]:
        """Agent positions and placeholders [N, 2] (m), commanded joint angles (rad)."""
        return self._core.state()

    def half_span(self, theta: float) -> float:
        """The formation's half-width across its heading at joint angle theta (rad), m."""
        if isinstance(theta, bool) or not isinstance(theta, (int, float, np.integer, np.floating)):
            raise config_error("theta", f"must be a number (rad), got {theta!r}")
        return self._core.half_span(float(theta))

    @property
    def core(self) -> _core.GalleryEnv:
        """The native env this facade steps (``vl_gym._core.GalleryEnv``), for what only the core
        offers (e.g. ``core.corridor(step_m)``); calling it bypasses the facade's checks and lock."""
        return self._core

    def __getstate__(self):
        # The core is rebuilt from the constructor arguments; reset to start an episode.
        return {"init_args": self._init_args}

    def __setstate__(self, state):
        config, render_mode, seed, kwargs = state["init_args"]
        self.__init__(config, render_mode=render_mode, seed=seed, **kwargs)


class GalleryVectorEnv(VectorEnv):
    """Many gallery episodes stepped natively in Rust (``num_threads`` threads, the calling
    one included; 0: one per core; GIL released).

    ``GalleryVectorEnv(num_envs=1, render_mode=None, max_episode_steps=None,
    autoreset_mode=AutoresetMode.NEXT_STEP, num_threads=0, copy=True, config=None,
    render_width=480, render_height=288, **kwargs)``.
    Observations are float32, rewards float64, terminations/truncations bool; info holds one
    array per key of ``INFO_KEYS`` (with ``_key`` masks) and ``is_success`` (``success``, under
    the name SB3 reads). ``copy=False`` returns the preallocated buffers themselves (overwritten
    by the next step). ``render_mode="human"`` shows the first ``HUMAN_TILES`` sub-envs' frames in
    a grid, in one window, at every reset and step."""

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 10, "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(
        self,
        num_envs: int = 1,
        render_mode: str | None = None,
        max_episode_steps: int | None = None,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        num_threads: int = 0,
        copy: bool = True,
        config=None,
        render_width: int = RENDER_SIZE[0],
        render_height: int = RENDER_SIZE[1],
        **kwargs,
    ):
        num_envs = count(num_envs, "num_envs", 1)
        check_render_mode(render_mode, self.metadata["render_modes"])
        if not isinstance(copy, (bool, np.bool_)):
            raise config_error("copy", f"must be True or False, got {copy!r}")
        self.render_size = (render_size(render_width, "render_width"), render_size(render_height, "render_height"))
        aliases = {m.name.lower(): m for m in AutoresetMode}
        try:
            mode = aliases.get(autoreset_mode, autoreset_mode) if isinstance(autoreset_mode, str) else autoreset_mode
            mode = AutoresetMode(mode)
        except ValueError:
            raise config_error(
                "autoreset_mode",
                f"must be an AutoresetMode or one of {[m.value for m in AutoresetMode]}, got {autoreset_mode!r}",
            ) from None
        if max_episode_steps is not None:
            kwargs["max_episode_steps"] = max_episode_steps
        self.config = build_env_config(config, **kwargs)
        core_mode = {
            AutoresetMode.NEXT_STEP: "next_step",
            AutoresetMode.SAME_STEP: "same_step",
            AutoresetMode.DISABLED: "disabled",
        }[mode]
        self._lock = threading.RLock()
        self._batch = NativeBatch(self.config, num_envs, num_threads, core_mode)
        self._core = self._batch.core
        self.num_envs = int(num_envs)
        self.render_mode = render_mode
        self.copy = copy
        self.interface = env_spec(self.config)
        self.metadata = {**self.metadata, "autoreset_mode": mode, "render_fps": render_fps(self.interface)}
        self._viewer: _Viewer | None = None
        self.shown_frame: np.ndarray | None = None
        """``human``: the frame the window shows (the sub-envs' grid), None before the first."""
        self._info_types = _info_types(self.interface)
        self.single_observation_space, self.single_action_space = spec_spaces(self.interface)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._all = np.ones(self.num_envs, np.bool_)

    @property
    def num_threads(self) -> int:
        """Threads asked for, the calling thread included (no more than one per core run)."""
        return self._core.num_threads

    @property
    def core(self) -> _core.VecEnv:
        """The native batch this facade steps (``vl_gym._core.VecEnv``), for what only the core
        offers; calling it bypasses the facade's checks and lock."""
        return self._core

    @property
    def batch(self) -> NativeBatch:
        """The native batch with its output buffers: ``batch.step(actions)`` steps it without the
        facade's checks (e.g. to time the core alone), writing into ``batch.obs``, ``batch.rewards``, ..."""
        return self._batch

    def _infos(self, rows: np.ndarray, mask: np.ndarray) -> dict[str, Any]:
        out: dict[str, Any] = {}
        if not mask.all():  # rows under a false mask read 0, as SyncVectorEnv leaves them
            rows = np.where(mask[:, None], rows, 0.0)
        for j, (k, dtype) in enumerate(self._info_types):
            out[k] = rows[:, j].astype(dtype)
            out[f"_{k}"] = mask.copy()
        # As the single env's info has it (SB3 and rl-zoo3 read success under this name).
        out["is_success"], out["_is_success"] = out["success"].copy(), mask.copy()
        return out

    @serialised
    def reset(self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | None = None):
        """Reset all sub-envs, or those in ``options["reset_mask"]``; seeds as SyncVectorEnv."""
        seeds = seed_list(seed, self.num_envs)
        mask = None
        check_options(options, ("reset_mask", "gallery"))
        options = dict(options or {})
        if "reset_mask" in options:
            mask = options.pop("reset_mask")
            # Checked in SyncVectorEnv's order, with its errors and words.
            if not isinstance(mask, np.ndarray):
                raise TypeError(f"`options['reset_mask']` must be a numpy array, got {type(mask)}")
            if mask.shape != (self.num_envs,):
                raise ValueError(f"`options['reset_mask']` must have shape `({self.num_envs},)`, got {mask.shape}")
            if mask.dtype != np.bool_:
                raise TypeError(f"`options['reset_mask']` must have `dtype=np.bool_`, got {mask.dtype}")
            if not mask.any():
                raise ValueError(
                    "`options['reset_mask']` must contain a boolean array with at least one True value, "
                    f"got reset_mask={mask}"
                )
            mask = np.ascontiguousarray(mask)
        bt = self._batch
        bt.reset(seeds, mask, gallery_json(options))
        infos = self._infos(bt.info, self._all if mask is None else mask)
        if self.render_mode == "human":
            self.render()
        return (bt.obs.copy() if self.copy else bt.obs), infos

    @serialised
    def step(self, actions):
        if np.ndim(actions) == 0:  # as SyncVectorEnv, which cannot iterate over it
            raise TypeError(f"actions must be one row per sub-env, shape {self.action_space.shape}; got {actions!r}")
        bt = self._batch
        bt.step(check_action(actions, self.action_space.shape))
        infos = self._infos(bt.info, self._all)
        if bt.has_final.any():
            final_obs = np.full(self.num_envs, None, dtype=object)
            for i in np.flatnonzero(bt.has_final):
                final_obs[i] = bt.final_obs[i].copy()
            infos["final_obs"], infos["_final_obs"] = final_obs, bt.has_final.copy()
            infos["final_info"] = self._infos(bt.final_info, bt.has_final)
            infos["_final_info"] = bt.has_final.copy()
        obs = bt.obs.copy() if self.copy else bt.obs
        if self.render_mode == "human":
            self.render()
        return obs, bt.rewards.copy(), bt.terminated.copy(), bt.truncated.copy(), infos

    def render(self):
        """``rgb_array``: a tuple of (render_height, render_width, 3) frames, one per sub-env, as
        :meth:`GalleryEnv.render`; ``human``: the first ``HUMAN_TILES`` of them in a grid, in a window."""
        if self.render_mode is None:
            return None
        shown = self.num_envs if self.render_mode == "rgb_array" else min(self.num_envs, HUMAN_TILES)
        frames = tuple(self._core.render(i, *self.render_size, RENDER_SPAN_M) for i in range(shown))
        if self.render_mode == "human":
            self.shown_frame = tile(list(frames))
            self._viewer = self._viewer or _Viewer()
            self._viewer.show(self.shown_frame)
            return None
        return frames

    def close_extras(self, **kwargs):
        """Closes the ``human`` window, if open."""
        if self._viewer is not None:
            self._viewer.close()
            self._viewer = None

    def course(self, index: int = 0) -> dict[str, Any]:
        """Sub-env ``index``'s current walls, centre line, start and exit."""
        return self._core.course(self._index(index))

    def set_gallery(self, gallery: Any = None) -> None:
        """From now on, resets without a gallery option (autoresets included) draw from
        ``gallery`` (any ``gallery`` config; ``None``: the config's again). Running episodes keep
        theirs; a bad gallery raises ``ConfigError`` and changes nothing."""
        self._batch.set_gallery(gallery)

    def state(self, index: int = 0) -> dict[str, Any]:
        """Sub-env ``index``'s agent positions, placeholders and joint angles."""
        return self._core.state(self._index(index))

    def _index(self, index: Any) -> int:
        if isinstance(index, bool) or not isinstance(index, (int, np.integer)) or not 0 <= index < self.num_envs:
            raise config_error("index", f"must be an integer in [0, {self.num_envs - 1}], got {index!r}")
        return int(index)
