"""The gallery task in plain NumPy, batched over B environments: what a user would write
without this project. Same dynamics as the Rust core (two-stage virtual-linkage fit, formation
feedback, placeholders with feed-forward, explicit Euler), the same reference integration from
actions, and the same per-step task work (agent clearances, look-ahead rays, progress along
the centre line, reward) on the paper's gallery.

    python benches/numpy_reference.py [--num-envs 1024] [--seconds 3]

Before timing, it checks that its agent trajectories match the Rust core's to 1e-9 m under the
same actions, then reports both rates side by side.
"""

from __future__ import annotations

import argparse
import json
import math
import time

import numpy as np

import vl_gym

PI = math.pi


def wrap(a):
    """Angles to (-pi, pi]."""
    w = a - 2 * PI * np.floor((a + PI) / (2 * PI))
    return np.where(w <= -PI, w + 2 * PI, w)


class Poses:
    """A batch of planar poses: origin (x, y), angle th and its cos/sin."""

    def __init__(self, x, y, th, c=None, s=None):
        self.x, self.y, self.th = x, y, th
        self.c = np.cos(th) if c is None else c
        self.s = np.sin(th) if s is None else s

    def apply(self, px, py):
        return self.x + self.c * px - self.s * py, self.y + self.s * px + self.c * py

    def compose(self, o: Poses) -> Poses:
        x, y = self.apply(o.x, o.y)
        return Poses(x, y, wrap(self.th + o.th), self.c * o.c - self.s * o.s, self.s * o.c + self.c * o.s)


def rigid_fit(bx, by, qx, qy):
    """Least-squares rigid fit per row: body (bx, by) [B, m] onto world (qx, qy) [B, m]."""
    bx0, by0, qx0, qy0 = bx[:, :1], by[:, :1], qx[:, :1], qy[:, :1]
    bx, by, qx, qy = bx - bx0, by - by0, qx - qx0, qy - qy0
    m = bx.shape[1]
    cbx, cby, cqx, cqy = bx.mean(1), by.mean(1), qx.mean(1), qy.mean(1)
    dot = (bx * qx + by * qy).sum(1) - m * (cbx * cqx + cby * cqy)
    cross = (bx * qy - by * qx).sum(1) - m * (cbx * cqy - cby * cqx)
    h = np.sqrt(dot * dot + cross * cross)
    c, s = dot / h, cross / h
    tx = cqx + qx0[:, 0] - (c * (cbx + bx0[:, 0]) - s * (cby + by0[:, 0]))
    ty = cqy + qy0[:, 0] - (s * (cbx + bx0[:, 0]) + c * (cby + by0[:, 0]))
    return Poses(tx, ty, np.arctan2(s, c), c, s)


class NumpyGallery:
    """B gallery envs on one fixed course, stepped with NumPy arrays."""

    def __init__(self, config: dict, course: dict, num_envs: int):
        self.cfg, self.B = config, num_envs
        self.links = [lk["agents"] for lk in config["linkage"]["links"]]
        self.spacing = [lk["spacing_m"] for lk in config["linkage"]["links"]]
        self.lengths = [(len(a) - 1) * sp for a, sp in zip(self.links, self.spacing)]
        self.n = config["linkage"]["n_agents"]
        self.k = len(self.links)
        lim = config["limits"]
        self.vmin, self.vmax = lim["min_speed_mps"], lim["max_speed_mps"]
        self.lat, self.turn = lim["max_lateral_mps"], math.radians(lim["max_heading_rate_deg"])
        self.jrate, self.tmin = math.radians(lim["max_joint_rate_deg"]), math.radians(lim["theta_min_deg"])
        self.dt, self.skip = config["dt"], config["frame_skip"]
        ctl = config["controller"]
        self.kp, self.lead_m, self.lead_a = ctl["kp"], ctl["max_lead_m"], math.radians(ctl["max_lead_deg"])
        self.r = config["agents"]["radius_m"]
        self.stations = np.array(config["sensing"]["stations_m"])
        self.range = config["sensing"]["max_range_m"]
        w = config["reward"]
        self.w = w
        # Wall segments (a, d) and free-side normals; solid above the upper wall, below the lower.
        segs, normals = [], []
        for pts, solid_left in zip(course["walls"], [True, False]):
            p = np.array(pts)
            for a, b in zip(p[:-1], p[1:]):
                d = b - a
                left = np.array([-d[1], d[0]]) / np.linalg.norm(d)
                segs.append((a, d))
                normals.append(-left if solid_left else left)
        self.sa = np.array([s[0] for s in segs])
        self.sd = np.array([s[1] for s in segs])
        self.sn = np.array(normals)
        cl = np.array(course["centerline"])
        self.cl_a, self.cl_d = cl[:-1], cl[1:] - cl[:-1]
        self.cl_len = np.linalg.norm(self.cl_d, axis=1)
        self.cl_cum = np.concatenate([[0.0], np.cumsum(self.cl_len)])[:-1]
        self.start_s, self.exit_s = course["start_s"], course["exit_s"]

    # --- kinematics -------------------------------------------------------------------------
    def relative(self, theta):
        """L_T_j(theta) for every link: list of k Poses over the batch."""
        B = self.B
        f = Poses(np.full(B, self.lengths[0]), np.zeros(B), np.full(B, PI))
        out = [f]
        for j in range(1, self.k):
            f = f.compose(Poses(np.full(B, self.lengths[j - 1]), np.zeros(B), theta[:, j - 1] - PI))
            out.append(f)
        return out

    def placeholders(self, base: Poses, rel):
        px = np.empty((self.B, self.n))
        py = np.empty((self.B, self.n))
        for j, agents in enumerate(self.links):
            f = base.compose(rel[j])
            m = np.arange(len(agents)) * self.spacing[j]
            px[:, agents] = f.x[:, None] + f.c[:, None] * m[None, :]
            py[:, agents] = f.y[:, None] + f.s[:, None] * m[None, :]
        return px, py

    def attitude(self, h, theta):
        return wrap(h + PI - 0.5 * theta[:, 0])

    # --- episode ----------------------------------------------------------------------------
    def reset_at_start(self):
        """Start every env at the course's start, heading along its first segment."""
        d = self.cl_d[0] / self.cl_len[0]
        self.reset(self.cl_a[0] + d * self.start_s, math.atan2(d[1], d[0]))

    def reset(self, start_xy, start_heading):
        B = self.B
        self.rx, self.ry = np.full(B, start_xy[0]), np.full(B, start_xy[1])
        self.h = np.full(B, start_heading)
        self.theta = np.full((B, self.k - 1), PI)
        pose = Poses(self.rx, self.ry, self.attitude(self.h, self.theta))
        self.px, self.py = self.placeholders(pose, self.relative(self.theta))
        self.fitted = Poses(np.zeros(B), np.zeros(B), np.zeros(B))
        self.prev_action = np.zeros((B, 3 + self.k - 1))
        self.mean_s = self.project(self.px, self.py)[0].mean(1)

    def fit(self, rel):
        frames = []
        for j, agents in enumerate(self.links):
            m = np.arange(len(agents)) * self.spacing[j]
            bx = np.broadcast_to(m, (self.B, len(agents)))
            frames.append(rigid_fit(bx, np.zeros_like(bx), self.px[:, agents], self.py[:, agents]))
        # Stage B over the tetrahedron vertices (0,0), (1,0), (0,1) of every link frame.
        v = [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0)]
        bx = np.stack([rel[j].apply(*v[m])[0] * np.ones(self.B) for j in range(self.k) for m in range(3)], 1)
        by = np.stack([rel[j].apply(*v[m])[1] * np.ones(self.B) for j in range(self.k) for m in range(3)], 1)
        qx = np.stack([frames[j].apply(*v[m])[0] for j in range(self.k) for m in range(3)], 1)
        qy = np.stack([frames[j].apply(*v[m])[1] for j in range(self.k) for m in range(3)], 1)
        self.fitted = rigid_fit(bx, by, qx, qy)

    def control(self, desired: Poses, theta, desired_next: Poses, theta_next):
        rel = self.relative(theta)
        self.fit(rel)
        f = self.fitted
        lx, ly = desired.x - f.x, desired.y - f.y
        turn = wrap(desired.th - f.th)
        dist, ang = np.hypot(lx, ly), np.abs(turn)
        limited = (dist > self.lead_m) | (ang > self.lead_a)
        sd = np.minimum(self.lead_m / np.maximum(dist, 1e-300), 1.0)
        sa = np.minimum(self.lead_a / np.maximum(ang, 1e-300), 1.0)
        cmd = Poses(
            np.where(limited, f.x + lx * sd, desired.x),
            np.where(limited, f.y + ly * sd, desired.y),
            np.where(limited, wrap(f.th + turn * sa), desired.th),
        )
        pdx, pdy = self.placeholders(cmd, rel)
        ndx, ndy = self.placeholders(desired_next, self.relative(theta_next))
        ff = np.where(limited[:, None], 0.0, 1.0)
        ux = ff * (ndx - pdx) / self.dt + self.kp * (pdx - self.px)
        uy = ff * (ndy - pdy) / self.dt + self.kp * (pdy - self.py)
        return ux, uy, pdx, pdy

    # --- task queries -------------------------------------------------------------------------
    def signed_distance(self, x, y):
        """Signed distance of points [B, n] to the nearest wall segment (brute force)."""
        px, py = x[..., None], y[..., None]
        ax, ay, dx, dy = self.sa[:, 0], self.sa[:, 1], self.sd[:, 0], self.sd[:, 1]
        t = np.clip(((px - ax) * dx + (py - ay) * dy) / (dx * dx + dy * dy), 0, 1)
        rx, ry = px - (ax + t * dx), py - (ay + t * dy)
        d2 = rx * rx + ry * ry
        i = d2.argmin(-1)
        side = np.take_along_axis(rx * self.sn[:, 0] + ry * self.sn[:, 1], i[..., None], -1)[..., 0]
        return np.sign(np.where(side == 0, 1, side)) * np.sqrt(np.take_along_axis(d2, i[..., None], -1)[..., 0])

    def rays(self, ox, oy, ux, uy):
        """Distance along +/- (ux, uy) from (ox, oy) [B, m] to the first wall, capped."""
        ax, ay, dx, dy = self.sa[:, 0], self.sa[:, 1], self.sd[:, 0], self.sd[:, 1]
        wx, wy = ax - ox[..., None], ay - oy[..., None]
        den = ux[..., None] * dy - uy[..., None] * dx
        den = np.where(np.abs(den) < 1e-15, np.nan, den)
        t = (wx * dy - wy * dx) / den
        u = (wx * uy[..., None] - wy * ux[..., None]) / den
        ok = (u >= 0) & (u <= 1)
        left = np.where(ok & (t >= 0), t, np.inf).min(-1)
        right = np.where(ok & (t < 0), -t, np.inf).min(-1)
        return np.minimum(left, self.range), np.minimum(right, self.range)

    def project(self, x, y):
        """Arc length and signed lateral offset (+ left) of each point on the centre line."""
        px, py = x[..., None], y[..., None]
        ax, ay = self.cl_a[:, 0], self.cl_a[:, 1]
        dx, dy = self.cl_d[:, 0] / self.cl_len, self.cl_d[:, 1] / self.cl_len
        along = (px - ax) * dx + (py - ay) * dy
        lo = np.where(np.arange(len(ax)) == 0, -np.inf, 0.0)
        hi = np.where(np.arange(len(ax)) == len(ax) - 1, np.inf, self.cl_len)
        t = np.clip(along, lo, hi)
        d2 = (px - (ax + t * dx)) ** 2 + (py - (ay + t * dy)) ** 2
        i = d2.argmin(-1)[..., None]
        lateral = dx * (py - ay) - dy * (px - ax)
        pick = lambda v: np.take_along_axis(np.broadcast_to(v, d2.shape), i, -1)[..., 0]  # noqa: E731
        return pick(self.cl_cum + t), pick(lateral)

    # --- one env step ---------------------------------------------------------------------------
    def step(self, action):
        a = np.clip(action.astype(np.float64), -1, 1)
        speed = self.vmin + 0.5 * (a[:, 0] + 1) * (self.vmax - self.vmin)
        lat, turn = a[:, 1] * self.lat, a[:, 2] * self.turn
        # The reference's speed is limited as a vector (forward and lateral scaled alike).
        over = np.hypot(speed, lat) / self.vmax
        speed, lat = np.where(over > 1, speed / over, speed), np.where(over > 1, lat / over, lat)
        jrate = a[:, 3:] * self.jrate
        track = np.zeros(self.B)
        for _ in range(self.skip):
            s, c = np.sin(self.h), np.cos(self.h)
            nx = self.rx + self.dt * (c * speed - s * lat)
            ny = self.ry + self.dt * (s * speed + c * lat)
            nh = wrap(self.h + self.dt * turn)
            nth = np.clip(self.theta + self.dt * jrate, self.tmin, PI)
            now = Poses(self.rx, self.ry, self.attitude(self.h, self.theta))
            nxt = Poses(nx, ny, self.attitude(nh, nth))
            ux, uy, pdx, pdy = self.control(now, self.theta, nxt, nth)
            track = np.maximum(track, np.sqrt(((self.px - pdx) ** 2 + (self.py - pdy) ** 2).max(1)))
            self.px, self.py = self.px + self.dt * ux, self.py + self.dt * uy
            self.rx, self.ry, self.h, self.theta = nx, ny, nh, nth
        clear = self.signed_distance(self.px, self.py) - self.r
        wall = (clear < 0).sum(1)
        dx, dy = self.px[:, :, None] - self.px[:, None, :], self.py[:, :, None] - self.py[:, None, :]
        pairs = ((dx * dx + dy * dy < (2 * self.r) ** 2).sum((1, 2)) - self.n) // 2
        s_agents, across = self.project(self.px, self.py)
        mean_s, success = s_agents.mean(1), (s_agents >= self.exit_s).all(1)
        sn, cs = np.sin(self.h), np.cos(self.h)
        coverage = across.max(1) - across.min(1)
        ox = self.rx[:, None] + self.stations[None, :] * cs[:, None]
        oy = self.ry[:, None] + self.stations[None, :] * sn[:, None]
        left, right = self.rays(ox, oy, np.broadcast_to(-sn[:, None], ox.shape), np.broadcast_to(cs[:, None], ox.shape))
        w = self.w
        reward = (
            w["progress"] * (mean_s - self.mean_s)
            + w["coverage"] * coverage * np.maximum(mean_s - self.mean_s, 0)
            - w["collision"] * (wall + pairs)
            - w["clearance"] * np.maximum(w["clearance_margin_m"] - clear.min(1), 0)
            - w["tracking"] * track
            - w["smoothness"] * ((a - self.prev_action) ** 2).mean(1)
            + w["success"] * success
        )
        self.mean_s, self.prev_action = mean_s, a
        obs = np.concatenate([left, right, track[:, None], coverage[:, None]], 1).astype(np.float32)
        return obs, reward


def check_against_core(steps: int = 40, num_envs: int = 8, seed: int = 0) -> float:
    """Max |position difference| (m) between NumPy and the Rust core under the same actions."""
    kw = dict(gallery="paper", terminate_on_collision=False, max_episode_steps=10_000)
    core = vl_gym.GalleryVectorEnv(num_envs=num_envs, **kw)
    core.reset(seed=seed)
    course = core.course(0)
    ref = NumpyGallery(core.config, course, num_envs)
    ref.reset_at_start()
    rng = np.random.default_rng(seed)
    worst = np.abs(
        np.stack([core.state(i)["positions"] for i in range(num_envs)]) - np.stack([ref.px, ref.py], -1)
    ).max()
    for _ in range(steps):
        a = rng.uniform(-1, 1, (num_envs, 4)).astype(np.float32)
        core.step(a)
        ref.step(a)
        rust = np.stack([core.state(i)["positions"] for i in range(num_envs)])
        worst = max(worst, np.abs(rust - np.stack([ref.px, ref.py], -1)).max())
    return float(worst)


def main(argv=None) -> dict:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--num-envs", type=int, default=1024)
    p.add_argument("--seconds", type=float, default=3.0)
    p.add_argument("--json")
    a = p.parse_args(argv)
    err = check_against_core()
    print(f"NumPy reference vs Rust core, max agent position difference over 40 env steps: {err:.3g} m")
    if not err <= 1e-9:
        raise SystemExit("the NumPy reference does not reproduce the core's trajectories; not timing it")
    from vl_gym.lab.bench import rate

    b = a.num_envs
    core = vl_gym.GalleryVectorEnv(num_envs=b, gallery="paper", terminate_on_collision=False, max_episode_steps=10_000)
    core_rate = rate(core, a.seconds)
    ref = NumpyGallery(core.config, core.course(0), b)
    ref.reset_at_start()
    rng = np.random.default_rng(0)
    acts = [rng.uniform(-1, 1, (b, 4)).astype(np.float32) for _ in range(8)]
    ref.step(acts[0])
    n, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < a.seconds:
        ref.step(acts[n % len(acts)])
        n += 1
    np_rate = n * b / (time.perf_counter() - t0)
    res = {
        "num_envs": b,
        "max_position_difference_m": err,
        "rust_env_steps_per_s": core_rate,
        "numpy_env_steps_per_s": np_rate,
        "ratio": core_rate / np_rate,
    }
    print(
        f"Rust core {core_rate:,.0f} env steps/s, NumPy {np_rate:,.0f} env steps/s: "
        f"{res['ratio']:.0f}x (B = {b}, paper gallery)"
    )
    if a.json:
        with open(a.json, "w") as f:
            json.dump(res, f, indent=2)
    return res


if __name__ == "__main__":
    main()
