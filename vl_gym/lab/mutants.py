"""Mutations of a gallery: the moves ``vl-gym evaluate --adversarial`` makes to the suite's and
the generator's galleries to find the ones nobody tuned for.

A gallery here is a ``walls`` config (``{"kind": "walls", "walls": [{"solid", "points"}],
"centerline", "start_s", "exit_s"}``, what :func:`walls_gallery` makes of an env's
``course()``). Most moves displace wall vertices in the frame of the centre line: each vertex
has an arc length ``s`` and an offset ``l`` (+ left) on its nearest centre-line segment, and a
move ``(ds, dl)`` shifts it along and across that segment. A mutant may be invalid (walls that
cross themselves) or impassable; building and certifying it decide, not this module. Moves
that bend or lengthen the course carry everything beyond a point rigidly, centre line included.
Pillar moves work on closed walls (obstacles standing in the corridor) in the frame of the
centre line at the pillar: one inserted in the free run across the line, one moved along and
across it, or one widened about its middle.
"""

from __future__ import annotations

import copy
from typing import Any

import numpy as np

MUTATIONS = (
    "move_vertex",
    "shorten_ramp",
    "shift_neck",
    "narrow_neck",
    "thin_wall",
    "widen_hall",
    "bend",
    "lengthen",
    "insert_pillar",
    "move_pillar",
    "widen_pillar",
)

PILLAR_WALL_GAP_M = 0.05
"""Least gap an inserted pillar keeps to the walls across the line (m)."""


def walls_gallery(course: dict[str, Any]) -> dict[str, Any]:
    """An env's ``course()`` (walls, their solid sides, centre line, start, exit) as a gallery config."""
    walls = [
        {"solid": side, "points": [list(map(float, p)) for p in pts]}
        for pts, side in zip(course["walls"], course["solid"])
    ]
    return {
        "kind": "walls",
        "walls": walls,
        "centerline": [list(map(float, p)) for p in course["centerline"]],
        "start_s": float(course["start_s"]),
        "exit_s": float(course["exit_s"]),
    }


class Frame:
    """The centre line as a frame: arc length and offset of points, and each point's segment
    direction and normal."""

    def __init__(self, centerline):
        c = np.asarray(centerline, float)
        self.a, d = c[:-1], np.diff(c, axis=0)
        self.length = np.linalg.norm(d, axis=1)
        self.dir = d / self.length[:, None]
        self.s0 = np.concatenate([[0.0], np.cumsum(self.length)[:-1]])

    def locate(self, p):
        """For points [N, 2]: (s, l, segment), each point on its nearest segment."""
        p = np.asarray(p, float)
        rel = p[:, None, :] - self.a[None]
        t = np.clip(np.einsum("nsk,sk->ns", rel, self.dir), 0.0, self.length)
        foot = self.a[None] + t[..., None] * self.dir[None]
        seg = np.argmin(np.linalg.norm(p[:, None, :] - foot, axis=2), axis=1)
        r = rel[np.arange(len(p)), seg]
        d = self.dir[seg]
        return self.s0[seg] + t[np.arange(len(p)), seg], d[:, 0] * r[:, 1] - d[:, 1] * r[:, 0], seg

    def point(self, s: float):
        """The centre line's point and unit direction at arc length ``s`` (clamped)."""
        i = int(np.clip(np.searchsorted(self.s0, s, side="right") - 1, 0, len(self.s0) - 1))
        return self.a[i] + (s - self.s0[i]) * self.dir[i], self.dir[i]


def _bump(s, centre: float, half: float, ramp: float):
    """1 within ``half`` of ``centre``, falling to 0 over ``ramp`` beyond it (cosine)."""
    x = np.clip((np.abs(s - centre) - half) / max(ramp, 1e-9), 0.0, 1.0)
    return 0.5 * (1.0 + np.cos(np.pi * x))


def _dense(points, step: float = 0.1) -> np.ndarray:
    """The same polyline with a vertex at least every ``step`` (m), so that moves bend it smoothly."""
    p = np.asarray(points, float)
    out = [p[:1]]
    for a, b in zip(p[:-1], p[1:]):
        k = max(1, int(np.ceil(np.linalg.norm(b - a) / step)))
        out.append(a + np.outer(np.arange(1, k + 1) / k, b - a))
    return np.concatenate(out)


def _displace(g: dict, frame: Frame, move, walls=None) -> None:
    """Shift every vertex of ``walls`` (default all) by ``move(s, l) -> (ds, dl)`` in its
    segment's frame (walls resampled first, see ``_dense``)."""
    for w in g["walls"] if walls is None else walls:
        p = _dense(w["points"])
        s, off, seg = frame.locate(p)
        ds, dl = move(s, off)
        d = frame.dir[seg]
        n = np.stack([-d[:, 1], d[:, 0]], axis=1)
        w["points"] = (p + np.asarray(ds)[..., None] * d + np.asarray(dl)[..., None] * n).round(4).tolist()


def _rigid_after(g: dict, frame: Frame, s_cut: float, transform) -> None:
    """Apply ``transform`` (points [N, 2] -> [N, 2]) to every vertex, walls' and centre line's,
    beyond arc length ``s_cut`` (lines resampled first, so that only a short segment spans the cut)."""
    for key_pts in [g["centerline"], *(w["points"] for w in g["walls"])]:
        p = _dense(key_pts)
        beyond = frame.locate(p)[0] > s_cut
        p[beyond] = transform(p[beyond])
        key_pts[:] = p.round(4).tolist()


def _keep_exit(g: dict, before: Frame) -> None:
    """The exit as far from the centre line's end as it was before the line changed."""
    g["exit_s"] = round(float(Frame(g["centerline"]).length.sum() - (before.length.sum() - g["exit_s"])), 4)


def is_closed(wall: dict) -> bool:
    """Whether a wall closes on itself: an obstacle's outline."""
    p = wall["points"]
    return len(p) > 3 and np.allclose(p[0], p[-1], atol=1e-9)


def _free_run(g: dict, origin, normal, reach: float = 3.0) -> tuple[float, float]:
    """The offsets (m, + along ``normal``) of the nearest wall crossings on either side of
    ``origin`` along ``normal``, capped at ``reach``."""
    lo, hi = -reach, reach
    for w in g["walls"]:
        p = np.asarray(w["points"], float)
        a, e = p[:-1], np.diff(p, axis=0)
        # origin + t·normal = a + u·e: solved for (t, u) segment by segment.
        den = normal[0] * -e[:, 1] + normal[1] * e[:, 0]
        ok = np.abs(den) > 1e-12
        r = a[ok] - origin
        t = (r[:, 0] * -e[ok, 1] + r[:, 1] * e[ok, 0]) / den[ok]
        u = (normal[0] * r[:, 1] - normal[1] * r[:, 0]) / den[ok]
        t = t[(u >= 0.0) & (u <= 1.0)]
        hi = min(hi, float(t[t >= 0.0].min(initial=reach)))
        lo = max(lo, float(t[t < 0.0].max(initial=-reach)))
    return lo, hi


def _pillar_outline(shape: str, half_along: float, half_across: float) -> np.ndarray:
    """A box, diamond or round (12 vertices) pillar's outline about the origin, (along, across),
    counter-clockwise, closed."""
    if shape == "box":
        pts = [(0.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0), (-1.0, -1.0)]
    elif shape == "diamond":
        pts = [(0.0, -1.0), (1.0, 0.0), (0.0, 1.0), (-1.0, 0.0)]
    else:
        a = -np.pi / 2 + 2 * np.pi * np.arange(12) / 12
        pts = list(zip(np.cos(a), np.sin(a)))
    out = np.asarray(pts + pts[:1], float)
    return out * [half_along, half_across]


def _pillar_move(g: dict, frame: Frame, rng: np.random.Generator, kind: str, centre: float):
    """The pillar moves: ``insert_pillar`` at arc length ``centre``, ``move_pillar`` and
    ``widen_pillar`` on one of the closed walls. Returns ``(gallery or None, description)``."""
    if kind == "insert_pillar":
        origin, d = frame.point(centre)
        n = np.array([-d[1], d[0]])
        lo, hi = _free_run(g, origin, n)
        half_across = float(rng.uniform(0.05, 0.3))
        room = (hi - lo) / 2 - PILLAR_WALL_GAP_M
        half_across = min(half_across, room - 0.01)
        if half_across < 0.05:
            return None, f"insert_pillar: no room across the line at s={centre:.2f}"
        at = float(rng.uniform(lo + PILLAR_WALL_GAP_M + half_across, hi - PILLAR_WALL_GAP_M - half_across))
        half_along = float(rng.uniform(0.05, 0.5))
        shape = ("box", "diamond", "round")[rng.integers(3)]
        local = _pillar_outline(shape, half_along, half_across) + [0.0, at]
        pts = origin + local[:, :1] * d + local[:, 1:] * n
        g["walls"].append({"solid": "left", "points": pts.round(4).tolist()})
        return g, f"insert_pillar {shape} {2 * half_along:.2f} x {2 * half_across:.2f} m at s={centre:.2f}, {at:+.2f} m"
    closed = [w for w in g["walls"] if is_closed(w)]
    if not closed:
        return None, f"{kind}: no closed wall"
    w = closed[rng.integers(len(closed))]
    p = np.asarray(w["points"], float)
    mid = p[:-1].mean(axis=0)
    s, _, seg = frame.locate(mid[None])
    d = frame.dir[seg[0]]
    n = np.array([-d[1], d[0]])
    if kind == "move_pillar":
        ds, dl = float(rng.normal(0.0, 0.3)), float(rng.normal(0.0, 0.15))
        w["points"] = (p + ds * d + dl * n).round(4).tolist()
        return g, f"move_pillar ({ds:+.2f}, {dl:+.2f}) m at s={s[0]:.2f}"
    along, across = float(rng.uniform(1.0, 1.5)), float(rng.uniform(1.1, 1.8))
    r = p - mid
    w["points"] = (mid + along * np.outer(r @ d, d) + across * np.outer(r @ n, n)).round(4).tolist()
    return g, f"widen_pillar x{along:.2f} along, x{across:.2f} across at s={s[0]:.2f}"


def mutate(
    gallery: dict[str, Any], rng: np.random.Generator, kind: str | None = None
) -> tuple[dict[str, Any] | None, str]:
    """A mutant of ``gallery`` by one move (``kind``, one of ``MUTATIONS``; default a random
    one) drawn with ``rng``, and a short description; ``None`` if the move found nothing to
    change. The original is unchanged."""
    g = copy.deepcopy(gallery)
    kind = kind or MUTATIONS[rng.integers(len(MUTATIONS))]
    frame = Frame(g["centerline"])
    lo, hi = g["start_s"] + 0.6, g["exit_s"]
    if hi <= lo:
        lo, hi = g["start_s"], g["exit_s"]
    centre = float(rng.uniform(lo, hi))
    half, ramp = float(rng.uniform(0.2, 1.5)), float(rng.uniform(0.05, 0.6))
    if kind == "move_vertex":
        walls = [w for w in g["walls"] if len(w["points"]) > 2] or g["walls"]
        w = walls[rng.integers(len(walls))]
        i = int(rng.integers(len(w["points"])))
        s, off, seg = frame.locate(np.asarray([w["points"][i]]))
        ds, dl = rng.normal(0.0, 0.1), rng.normal(0.0, 0.05)
        d = frame.dir[seg[0]]
        p = np.asarray(w["points"][i]) + ds * d + dl * np.array([-d[1], d[0]])
        w["points"][i] = p.round(4).tolist()
        return g, f"move_vertex ({ds:+.2f}, {dl:+.2f}) m at s={s[0]:.2f}"
    if kind == "shorten_ramp":
        # Vertices about a place where a wall turns across the line are drawn towards it.
        pts = np.concatenate([np.asarray(w["points"], float) for w in g["walls"]])
        s, off, _ = frame.locate(pts)
        steep = np.flatnonzero(np.abs(np.diff(off)) > 0.02)
        if len(steep):
            centre = float(s[steep[rng.integers(len(steep))]])
        keep = float(rng.uniform(0.2, 0.7))
        _displace(g, frame, lambda s, off: (-(1 - keep) * (s - centre) * _bump(s, centre, half, ramp), 0 * off))
        return g, f"shorten_ramp x{keep:.2f} about s={centre:.2f}"
    if kind in ("shift_neck", "narrow_neck", "widen_hall"):
        if kind == "shift_neck":
            by = float(rng.choice([-1, 1]) * rng.uniform(0.05, 0.25))
            _displace(g, frame, lambda s, off: (0 * s, by * _bump(s, centre, half, ramp)))
        else:
            by = float(rng.uniform(0.01, 0.08) if kind == "narrow_neck" else rng.uniform(0.1, 0.8))
            sign = -1.0 if kind == "narrow_neck" else 1.0
            _displace(g, frame, lambda s, off: (0 * s, sign * np.sign(off) * by * _bump(s, centre, half, ramp)))
        return g, f"{kind} {by:+.2f} m over s={centre - half:.2f}..{centre + half:.2f}"
    if kind == "thin_wall":
        # One wall's part nearest the centre line squeezed along it: a thin blade or spike.
        w = g["walls"][rng.integers(len(g["walls"]))]
        s, off, _ = frame.locate(_dense(w["points"]))
        inside = (s > lo) & (s < hi)
        if not inside.any():
            return None, "thin_wall: no part of the wall along the course"
        centre = float(s[inside][np.argmin(np.abs(off[inside]))])
        keep = float(rng.uniform(0.1, 0.4))
        _displace(g, frame, lambda s, off: (-(1 - keep) * (s - centre) * _bump(s, centre, half, ramp), 0 * off), [w])
        return g, f"thin_wall x{keep:.2f} about s={centre:.2f}"
    if kind == "bend":
        angle = float(rng.choice([-1, 1]) * np.radians(rng.uniform(10, 35)))
        pivot, _ = frame.point(centre)
        c, sn = np.cos(angle), np.sin(angle)
        rot = np.array([[c, -sn], [sn, c]])
        _rigid_after(g, frame, centre, lambda p: (p - pivot) @ rot.T + pivot)
        _keep_exit(g, frame)
        return g, f"bend {np.degrees(angle):+.0f} deg at s={centre:.2f}"
    if kind == "lengthen":
        by = float(rng.uniform(0.5, 3.0))
        _, d = frame.point(centre)
        _rigid_after(g, frame, centre, lambda p: p + by * d)
        _keep_exit(g, frame)
        return g, f"lengthen +{by:.2f} m at s={centre:.2f}"
    if kind in ("insert_pillar", "move_pillar", "widen_pillar"):
        return _pillar_move(g, frame, rng, kind, centre)
    raise ValueError(f"unknown mutation {kind!r}; one of {MUTATIONS}")
