"""Analytic planners as policies: ``predict(obs, deterministic=True)`` like an SB3 model.

Each is built from the env it drives (a ``GalleryEnv``, ``GalleryVectorEnv`` or the SB3
``VecEnv``, wrapped or not) and runs on single and batched observations alike. They run in the
core (``src/plan/``), batched and with the GIL released; keyword arguments are their settings
(``planner.settings`` lists every one with its value):

- :class:`PaperSchedule`: the paper's planner, Eqs. 13-15, replayed in time: 0.2 m/s along the
  centre line, the joint angle held at 180 deg for 4 s, folded at 20 deg/s to 60 deg by 10 s.
  It ignores the walls, so it fails where a gallery narrows early or off-centre. Settings:
  ``speed`` (m/s), ``keyframes`` ([t_s, deg] pairs), ``k_heading``, ``k_lateral``.
- :class:`GeometricPlanner`: reads the look-ahead wall distances, picks the largest joint angle
  whose formation fits the narrowest corridor ahead with a margin, steers the tip line to the
  corridor's centre and the heading along the centre line, and slows down while the formation
  does not fit yet. Settings: ``margin_m``, ``slow_mps``, ``k_heading``, ``k_lateral``, ``follow``.
- :class:`CentreLinePlanner`: sees the whole gallery (the free corridor along the centre line
  and where the formation is on it), plans the widest joint angle that fits at every arc length,
  and flies as fast as it can still fold and shift in time, the heading on the centre line. A
  heuristic that sees the map, so a baseline: it fails where a neck is offset behind short ramps.
  Settings: ``margin_m``, ``horizon_m``, ``k_lateral``, ``k_heading``, ``step_m``, ``follow``,
  ``fold_slack_deg`` and ``shift_slack`` (the fold, and the share of the margin, that its speed
  rule lets pass: 3 deg and 0.5; 0 and 0 stop for any).
- :class:`OraclePlanner`: an upper bound in fact. At each episode's start it searches the
  formation's configurations for the whole course (the certificate's search, see
  :func:`vl_gym.check_gallery`) for the path that keeps ``margin_m`` from the walls where it can,
  with the widest formation across the corridor, then flies it as fast as the action limits
  allow. Every gallery the certificate passes has a path. Settings: ``margin_m``,
  ``coverage_weight``, ``centring_weight`` (what keeping off the centre line costs; 0 by
  default), ``stop_weight``, ``coarse`` and ``fine`` (lattices, keys of the certificate's
  ``check``), ``follow``, and ``rule_first`` (CentreLinePlanner's settings, e.g.
  ``{"margin_m": 0.045}``: fly its rule on every course where it reaches the exit without a
  collision in a nominal episode, tried before the course's first episode, and search only
  the others; a teacher that acts like the rule wherever the rule passes).

CentreLinePlanner and OraclePlanner read their env's courses and agents, so they drive only the
env they were built from. GeometricPlanner, CentreLinePlanner and OraclePlanner slow down while
the agents trail their placeholders (``follow=True``): the formation feedback reaches the
planner, so a speed limit, drift or a stuck agent slows the formation instead of tearing its
shape.
"""

from __future__ import annotations

import json
from typing import Any

import numpy as np

from . import _core
from .config import to_json

_PAPER = _core.paper_schedule()
PAPER_KEYFRAMES = [tuple(k) for k in _PAPER["theta_keyframes_deg"]]
PAPER_SPEED = _PAPER["speed_mps"]


def _find(env: Any, attr: str) -> Any:
    """``attr`` of ``env`` or of the env it wraps (gymnasium ``.env``, SB3 ``.venv``): the first
    layer that sets it itself or whose class defines it (wrappers that forward attributes are
    passed through, not asked)."""
    seen = 0
    while env is not None and seen < 32:
        if attr in getattr(env, "__dict__", {}) or isinstance(getattr(type(env), attr, None), property):
            return getattr(env, attr)
        env = getattr(env, "env", None) or getattr(env, "venv", None)
        seen += 1
    raise ValueError(f"cannot find {attr!r}: build the baseline from a vl_gym env (wrapped or not)")


class _Planner:
    """A core planner of ``kind`` for the env it is built from."""

    kind = ""

    def __init__(self, env: Any, **settings: Any):
        self.config: dict[str, Any] = _find(env, "config")
        self._planner = _core.Planner(to_json(self.config), self.kind, to_json(settings, "planner"))
        self._env = _find(env, "core") if self._planner.needs_env else None

    @property
    def settings(self) -> dict[str, Any]:
        """Every setting with its value (defaults filled)."""
        return json.loads(self._planner.settings_json)

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True, active=None):
        """Actions for a single observation [obs_dim] or a batch [B, obs_dim]; returns
        ``(actions, None)`` like an SB3 model. ``active`` [B] (bool), if given, names the rows to
        act for: the others get zeros and nothing is planned for them (a rollout's finished
        envs, whose next episodes it does not count), and they plan afresh when next active."""
        obs = np.asarray(observation, dtype=np.float64)
        single = obs.ndim == 1
        mask = None if active is None else np.ascontiguousarray(np.atleast_1d(active), dtype=bool)
        act = self._planner.act(np.ascontiguousarray(np.atleast_2d(obs)), self._env, mask)
        return (act[0] if single else act), None


class PaperSchedule(_Planner):
    """Eqs. 13-15 replayed in time (see the module docstring)."""

    kind = "paper"


class GeometricPlanner(_Planner):
    """The largest safe joint angle and the corridor's middle from the look-ahead rays (see
    the module docstring and ``src/plan/geometric.rs``)."""

    kind = "geometric"


class CentreLinePlanner(_Planner):
    """The widest joint angle along the centre line, from the whole gallery (see the module
    docstring and ``src/plan/centreline.rs``); drives only the env it was built from."""

    kind = "centreline"


class OraclePlanner(_Planner):
    """The search-based oracle (see the module docstring and ``src/plan/oracle.rs``); drives
    only the env it was built from."""

    kind = "oracle"


def rollout(env, policy, seed: int | None = None, options: dict | None = None) -> dict[str, Any]:
    """Run one episode of a single env with ``policy.predict``; return its final info plus
    ``return``, ``steps`` and the per-step ``theta``/``positions`` history."""
    obs, info = env.reset(seed=seed, options=options)
    total, steps, thetas, positions = 0.0, 0, [], []
    core = env.unwrapped
    while True:
        action, _ = policy.predict(obs, deterministic=True)
        obs, reward, terminated, truncated, info = env.step(action)
        total += reward
        steps += 1
        st = core.state
        thetas.append(st["theta"].copy())
        positions.append(st["positions"].copy())
        if terminated or truncated:
            break
    return {**info, "return": total, "steps": steps, "theta": np.array(thetas), "positions": np.array(positions)}
