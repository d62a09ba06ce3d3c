"""Analytic planners as policies: ``predict(obs, deterministic=True)`` like an SB3 model.

Each is built from the env it drives (a ``GalleryEnv``, ``GalleryVectorEnv`` or the SB3
``VecEnv``, wrapped or not) and runs on single and batched observations alike. PaperSchedule
and GeometricPlanner read only the observation; OraclePlanner also reads its env's courses and
agent positions:

- :class:`PaperSchedule`: the paper's planner, Eqs. 13-15, replayed in time: 0.2 m/s along the
  centre line, the joint angle held at 180 deg for 4 s, folded at 20 deg/s to 60 deg by 10 s.
  It ignores the walls, so it fails where a gallery narrows early or off-centre.
- :class:`GeometricPlanner`: reads the look-ahead wall distances, picks the largest joint angle
  whose formation fits the narrowest corridor ahead with a margin, steers the tip line to the
  corridor's centre and the heading along the centre line, and slows down while the formation
  does not fit yet.
- :class:`OraclePlanner`: sees the whole gallery (the free corridor along the centre line and
  where the formation is on it), plans the widest joint angle that fits at every arc length,
  and flies as fast as it can still fold and shift in time: the upper bound of the reports.

GeometricPlanner and OraclePlanner also slow down while the agents trail their placeholders
(``follow=True``, see :meth:`_Planner.follow`): the formation feedback reaches the planner, so
a speed limit, drift or a stuck agent slows the formation instead of tearing its shape.
"""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np

from . import _core

_PAPER = _core.paper_schedule()
PAPER_KEYFRAMES = [tuple(k) for k in _PAPER["theta_keyframes_deg"]]
PAPER_SPEED = _PAPER["speed_mps"]
LAG_FREE_M, LAG_SPAN_M, LAG_MIN = 0.02, 0.05, 0.25


def _find(env: Any, attr: str) -> Any:
    """``attr`` of ``env`` or of the env it wraps (gymnasium ``.env``, SB3 ``.venv``)."""
    seen = 0
    while env is not None and seen < 32:
        value = env.__dict__.get(attr) if hasattr(env, "__dict__") else None
        if value is not None:
            return value
        env = getattr(env, "env", None) or getattr(env, "venv", None)
        seen += 1
    raise ValueError(f"cannot find {attr!r}: build the baseline from a vl_gym env (wrapped or not)")


class _Planner:
    """Shared plumbing: the env's interface (observation layout, action scaling) and config."""

    def __init__(self, env: Any):
        self.config: dict[str, Any] = _find(env, "config")
        spec: dict[str, Any] = _find(env, "interface")
        obs = spec["observation"]
        self.index = {v["label"]: i for i, v in enumerate(obs)}
        act = {v["label"]: v for v in spec["action"]}
        self.v_min, self.v_max = act["speed"]["low"], act["speed"]["high"]
        self.lat_max = act["lateral"]["high"]
        self.turn_max = act["heading_rate"]["high"]
        self.n_joints = spec["n_joints"]
        self.rate_max = act["joint_rate[0]"]["high"] if self.n_joints else 0.0
        self.theta_min = spec["theta_min_rad"]
        self.env_dt = spec["env_step_s"]
        self.left = [i for i, v in enumerate(obs) if v["name"] == "wall_left"]
        self.right = [i for i, v in enumerate(obs) if v["name"] == "wall_right"]
        self.stations = [obs[i]["station_m"] for i in self.left]
        self.radius = self.config["agents"]["radius_m"]
        # Half-span of the formation against theta_1, tabulated once.
        self._thetas = np.linspace(self.theta_min, math.pi, 121)
        self._spans = np.array(_core.half_spans(json.dumps(self.config), self._thetas.tolist()))

    def col(self, obs: np.ndarray, name: str) -> np.ndarray:
        return obs[:, self.index[name]]

    def theta_cmd(self, obs: np.ndarray, j: int) -> np.ndarray:
        return self.theta_min + self.col(obs, f"theta_cmd[{j}]") * (math.pi - self.theta_min)

    def speed_action(self, v: np.ndarray | float) -> np.ndarray:
        return np.clip(2.0 * (np.asarray(v) - self.v_min) / max(self.v_max - self.v_min, 1e-9) - 1.0, -1.0, 1.0)

    def joint_action(self, target: np.ndarray, current: np.ndarray) -> np.ndarray:
        return np.clip((target - current) / (self.rate_max * self.env_dt + 1e-12), -1.0, 1.0)

    def follow(self, obs: np.ndarray, v: np.ndarray | float) -> np.ndarray:
        """Speed ``v`` (m/s) scaled down while the agents trail their placeholders by more than
        ``LAG_FREE_M`` (``tracking`` in the observation), linearly to ``LAG_MIN`` of it at
        ``LAG_SPAN_M`` more; nominal agents trail by far less, so their speed is unchanged."""
        lag = np.maximum(obs[..., self.index["tracking"]] - LAG_FREE_M, 0.0)
        return v * np.clip(1.0 - lag / LAG_SPAN_M, LAG_MIN, 1.0)

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        """Actions for a single observation [obs_dim] or a batch [B, obs_dim]; returns
        ``(actions, None)`` like an SB3 model."""
        obs = np.asarray(observation, dtype=np.float64)
        single = obs.ndim == 1
        act = self._act(np.atleast_2d(obs)).astype(np.float32)
        return (act[0] if single else act), None

    def _act(self, obs: np.ndarray) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError


class PaperSchedule(_Planner):
    """Eqs. 13-15 replayed in time (see the module docstring)."""

    def __init__(
        self,
        env: Any,
        speed: float = PAPER_SPEED,
        keyframes=PAPER_KEYFRAMES,
        k_heading: float = 2.0,
        k_lateral: float = 2.0,
    ):
        super().__init__(env)
        self.speed, self.k_heading, self.k_lateral = speed, k_heading, k_lateral
        self.kf_t = np.array([k[0] for k in keyframes])
        self.kf_theta = np.radians([k[1] for k in keyframes])

    def theta_d(self, t: np.ndarray) -> np.ndarray:
        """Eq. 15 at times ``t`` (s), rad."""
        return np.interp(t, self.kf_t, self.kf_theta)

    def _act(self, obs: np.ndarray) -> np.ndarray:
        t = self.col(obs, "time")
        act = np.zeros((len(obs), 3 + self.n_joints))
        act[:, 0] = self.speed_action(self.speed)
        act[:, 1] = np.clip(-self.k_lateral * self.col(obs, "lateral") / self.lat_max, -1, 1)
        act[:, 2] = np.clip(-self.k_heading * self.col(obs, "heading") / self.turn_max, -1, 1)
        act[:, 3] = self.joint_action(self.theta_d(t + self.env_dt), self.theta_cmd(obs, 0))
        for j in range(1, self.n_joints):
            act[:, 3 + j] = self.joint_action(np.full(len(obs), math.pi), self.theta_cmd(obs, j))
        return act


class GeometricPlanner(_Planner):
    """Largest safe joint angle and the corridor's centre line ahead (see the module docstring).

    At station k (s_k metres along the heading from the tip) the rays give the free interval
    [-R_k, L_k] across the tip line. At joint angle theta the arrow is w_k(theta) wide there:
    the full half-span for stations ahead (the formation will pass them), growing from 0 at
    the tip for stations behind. A lateral shift y of the tip line is safe at station k if
    -R_k + w_k + r + margin <= y <= L_k - w_k - r - margin; stations ahead allow for the
    shift the formation can still make before it gets there. The planner takes the largest
    theta for which some shift is safe at every station, and steers to the middle of the
    safe shifts."""

    def __init__(
        self,
        env: Any,
        margin_m: float = 0.03,
        slow_mps: float = 0.08,
        k_heading: float = 2.0,
        k_lateral: float = 3.0,
        follow: bool = True,
    ):
        super().__init__(env)
        self.margin, self.slow, self.follow_agents = margin_m, slow_mps, follow
        self.k_heading, self.k_lateral = k_heading, k_lateral
        st = np.array(self.stations)
        tan_half = np.tan(self._thetas / 2)
        # w[k, t]: the formation's half-width at station k for theta t (m).
        behind = np.minimum(np.maximum(-st, 0.0)[:, None] * tan_half[None, :], self._spans[None, :])
        self._width = np.where(st[:, None] > 0.0, self._spans[None, :], behind) + self.radius + self.margin
        # Lateral shift still possible before reaching a station ahead, at half the top rate.
        self._slack = 0.5 * self.lat_max * np.maximum(st, 0.0) / max(self.v_max, 1e-9)

    def safe_shifts(self, left: np.ndarray, right: np.ndarray, stations=slice(None), slack_scale: float = 1.0):
        """Per observation and theta: the interval [lo, hi] of safe lateral shifts now (m),
        and whether every station is wide enough at all."""
        w, slack = self._width[None, stations], slack_scale * self._slack[None, stations, None]
        lo_k = -right[:, stations, None] + w
        hi_k = left[:, stations, None] - w
        wide = (lo_k <= hi_k).all(axis=1)
        return (lo_k - slack).max(axis=1), (hi_k + slack).min(axis=1), wide

    def _act(self, obs: np.ndarray) -> np.ndarray:
        left, right = obs[:, self.left], obs[:, self.right]
        lo, hi, wide = self.safe_shifts(left, right)
        ok = wide & (lo <= hi)
        # Spans grow with theta: the last feasible entry is the largest; none -> theta_min.
        best = np.where(ok.any(axis=1), ok.shape[1] - 1 - np.argmax(ok[:, ::-1], axis=1), 0)
        rows = np.arange(len(obs))
        theta_goal = self._thetas[best]
        shift = np.where(ok[rows, best], 0.5 * (lo[rows, best] + hi[rows, best]), 0.5 * (left - right)[:, 1])
        theta = self.theta_cmd(obs, 0)
        # Slow down while the current shape is not safe where the formation is and just ahead.
        near = [k for k, s in enumerate(self.stations) if s <= 0.3]
        now_lo, now_hi, _ = self.safe_shifts(left, right, near, slack_scale=0.0)
        cur = np.clip(np.searchsorted(self._thetas, theta - 1e-9), 0, len(self._thetas) - 1)
        # Half the margin may be used up here: the margin is for planning, not for stopping.
        tol = 0.5 * self.margin
        safe_now = (now_lo[rows, cur] <= tol) & (now_hi[rows, cur] >= -tol)
        # Never steer out of the room the arrow has where it is (a curve ahead moves the far
        # stations' corridor sideways; the heading, not a shift, follows it).
        room = now_lo[rows, cur] <= now_hi[rows, cur]
        shift = np.where(room, np.clip(shift, now_lo[rows, cur], now_hi[rows, cur]), shift)
        act = np.zeros((len(obs), 3 + self.n_joints))
        fast = safe_now
        v = np.where(fast, self.v_max, self.slow)
        act[:, 0] = self.speed_action(self.follow(obs, v) if self.follow_agents else v)
        act[:, 1] = np.clip(self.k_lateral * shift / self.lat_max, -1, 1)
        act[:, 2] = np.clip(-self.k_heading * self.col(obs, "heading") / self.turn_max, -1, 1)
        act[:, 3] = self.joint_action(theta_goal, theta)
        for j in range(1, self.n_joints):
            act[:, 3 + j] = self.joint_action(np.full(len(obs), math.pi), self.theta_cmd(obs, j))
        return act


class OraclePlanner(_Planner):
    """Plans from the whole gallery (see the module docstring); built from the env it drives
    and reading that env's courses and agent positions, so it drives only that env.

    At arc length s the corridor is free across the centre line from lo(s) to hi(s). The arrow
    at joint angle theta is w(theta) wide on either side, narrowing to 0 at the tip for the part
    behind it; the tip line at offset y fits at s if every station the formation covers leaves
    room for it with ``margin_m``; theta_fit(s) is the largest theta for which some y fits. The
    planner commands the largest theta from which theta_fit can still be reached at every
    station ahead (folding at the top joint rate) and that fits where the tip line is now;
    steers into the room it will need 0.3 m ahead without leaving the room it has; and flies at
    the top speed unless folding or shifting in time needs it slower."""

    def __init__(
        self,
        env: Any,
        margin_m: float = 0.02,
        horizon_m: float = 3.0,
        k_lateral: float = 3.0,
        k_heading: float = 2.0,
        step_m: float = 0.02,
        follow: bool = True,
    ):
        super().__init__(env)
        self.follow_agents = follow
        self.core = _find(env, "_core")
        self.vector = hasattr(self.core, "num_envs")
        self.margin, self.horizon, self.step = margin_m, horizon_m, step_m
        self.k_lateral, self.k_heading = k_lateral, k_heading
        self.tip_agent = self.config["linkage"]["links"][0]["agents"][-1]
        self.time = self.index["time"]
        self.plans: dict[int, dict[str, np.ndarray]] = {}
        # The arrow u metres behind its tip is min(u tan(theta/2), span) wide on either side
        # (GeometricPlanner's model); its tip covers stations from its depth behind to 6 cm ahead.
        self._tan = np.tan(self._thetas / 2)
        depth = float(np.clip(np.max(self._spans / np.maximum(self._tan, 1e-9)), 0.0, 1.0))
        self._window = np.arange(-round(depth / step_m), round(0.06 / step_m) + 1)
        self._clear = self.radius + margin_m

    def _course(self, i: int) -> tuple[dict, dict]:
        if self.vector:
            return self.core.course(i), self.core.corridor(i, self.step)
        return self.core.course(), self.core.corridor(self.step)

    def _room(self, lo: np.ndarray, hi: np.ndarray, k: np.ndarray, it: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The tip line offsets [low, high] at which the arrow at theta index ``it[j]`` fits with
        its tip at station ``k[j]``: every station it covers leaves it room."""
        low, high = np.full(len(k), -np.inf), np.full(len(k), np.inf)
        for o in self._window:
            kk = np.clip(k + o, 0, len(lo) - 1)
            behind = max(-o * self.step, 0.0)
            w = (np.minimum(behind * self._tan[it], self._spans[it]) if o < 0 else self._spans[it]) + self._clear
            low, high = np.maximum(low, lo[kk] + w), np.minimum(high, hi[kk] - w)
        return low, high

    def _plan(self, i: int) -> dict[str, np.ndarray]:
        course, cor = self._course(i)
        s, lo, hi = cor["s"], np.nan_to_num(cor["lo"], nan=0.0), np.nan_to_num(cor["hi"], nan=0.0)
        n, nt = len(s), len(self._thetas)
        k, it = np.repeat(np.arange(n), nt), np.tile(np.arange(nt), n)
        low, high = self._room(lo, hi, k, it)
        low, high = low.reshape(n, nt), high.reshape(n, nt)
        ok = low <= high
        # Spans grow with theta: the last feasible entry is the widest; none -> theta_min.
        best = np.where(ok.any(axis=1), nt - 1 - np.argmax(ok[:, ::-1], axis=1), 0)
        cl = np.asarray(course["centerline"])
        # low/high[k, t]: the room of the tip line with the tip at station k at theta index t.
        return {"s": s, "low": low, "high": high, "fit": best, "a": cl[:-1], "d": cl[1:] - cl[:-1]}

    def _tip_s(self, i: int, plan: dict[str, np.ndarray]) -> float:
        st = self.core.state(i) if self.vector else self.core.state()
        p = st["positions"][self.tip_agent]
        a, d = plan["a"], plan["d"]
        length = np.linalg.norm(d, axis=1)
        t = np.clip(((p - a) * d).sum(1) / length**2, 0.0, 1.0)
        dist = np.linalg.norm(a + t[:, None] * d - p, axis=1)
        j = int(np.argmin(dist))
        return float(np.concatenate([[0.0], np.cumsum(length)])[j] + t[j] * length[j])

    def _act(self, obs: np.ndarray) -> np.ndarray:
        act = np.zeros((len(obs), 3 + self.n_joints))
        for i in range(len(obs)):
            if i not in self.plans or obs[i, self.time] == 0.0:
                self.plans[i] = self._plan(i)
            act[i] = self._act_one(obs[i], self.plans[i], self._tip_s(i, self.plans[i]))
        return act

    def _act_one(self, o: np.ndarray, plan: dict[str, np.ndarray], s_tip: float) -> np.ndarray:
        s = plan["s"]
        k0 = int(np.clip(round(s_tip / self.step), 0, len(s) - 1))
        k = np.arange(k0, min(len(s), k0 + int(self.horizon / self.step) + 1))
        dist = np.maximum(s[k] - s_tip, 1e-3)
        theta_fit = self._thetas[plan["fit"][k]]
        theta = self.theta_min + o[self.index["theta_cmd[0]"]] * (math.pi - self.theta_min)
        y = o[self.index["lateral"]]
        # Where the tip line must be at each station, with the arrow folded to what fits there.
        now = np.clip(np.searchsorted(self._thetas, theta - 1e-9), 0, len(self._thetas) - 1)
        it = np.minimum(plan["fit"][k], now)
        low, high = plan["low"][k, it], plan["high"][k, it]
        # Slow enough to fold and to shift before each station ahead.
        v = self.v_max
        fold = theta - theta_fit
        late = fold > 1e-3
        if late.any():
            v = min(v, float(np.min(self.rate_max * dist[late] / fold[late])))
        shift = np.maximum(low - y, y - high)
        late = shift > 1e-3
        if late.any():
            v = min(v, float(np.min(0.5 * self.lat_max * dist[late] / shift[late])))
        # The widest angle from which every station ahead can still be reached at top speed.
        goal = min(math.pi, float(np.min(theta_fit + self.rate_max * dist / self.v_max)), float(theta_fit[0]))
        # Open no wider than fits where the tip line is now (shift first, then open).
        fits_here = (plan["low"][k0] <= y + 1e-3) & (y - 1e-3 <= plan["high"][k0])
        if fits_here.any():
            goal = min(goal, float(self._thetas[len(fits_here) - 1 - np.argmax(fits_here[::-1])]))
        j = min(len(k) - 1, int(0.3 / self.step))
        y_goal = float(np.clip(y, low[j], high[j])) if low[j] <= high[j] else 0.5 * float(low[j] + high[j])
        if low[0] <= high[0]:  # never leave the room the arrow has where it is
            y_goal = float(np.clip(y_goal, low[0], high[0]))
        a = np.zeros(3 + self.n_joints)
        a[0] = self.speed_action(self.follow(o, v) if self.follow_agents else v)
        a[1] = np.clip(self.k_lateral * (y_goal - y) / self.lat_max, -1, 1)
        a[2] = np.clip(-self.k_heading * o[self.index["heading"]] / self.turn_max, -1, 1)
        a[3] = self.joint_action(np.array(goal), np.array(theta))
        for j in range(1, self.n_joints):
            other = self.theta_min + o[self.index[f"theta_cmd[{j}]"]] * (math.pi - self.theta_min)
            a[3 + j] = self.joint_action(np.array(math.pi), np.array(other))
        return a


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
