#!/usr/bin/env python3
"""Writes the hand-designed benchmark galleries of this folder (one TOML file each) from the
designs listed below: `python configs/galleries/author.py`.

Each design is drawn by hand: a centre line made of straight runs and circular arcs, and a
corridor around it given by keyframes ``(s, centre offset, half-width)`` in metres along the
centre line (offset + left). ``sharp`` designs join keyframes with straight wall segments
(corners where they meet); smooth ones blend them with a cosine. The walls are the
corridor's two edges; free space is between them, but for the pillars a design may stand in it
(closed walls: boxes, diamonds or round pillars, given by their extent along and across the
centre line). The suite is a test set: no training generator reads it.
"""

from __future__ import annotations

import math
from pathlib import Path

HERE = Path(__file__).resolve().parent
STEP = 0.1  # wall sampling along the centre line (m), and at every keyframe


def centre_line(pieces):
    """Points and headings every STEP m along runs ("straight", L) and arcs ("arc", L, turn_deg)."""
    x, y, h, s = 0.0, 0.0, 0.0, 0.0
    out = [(0.0, x, y, h)]
    for p in pieces:
        length = p[1]
        rate = math.radians(p[2]) / length if p[0] == "arc" else 0.0
        n = max(1, math.ceil(length / STEP))
        for _ in range(n):
            d = length / n
            hm = h + 0.5 * rate * d
            x, y, h, s = x + d * math.cos(hm), y + d * math.sin(hm), h + rate * d, s + d
            out.append((s, x, y, h))
    return out


def interp(keys, s, sharp):
    """(offset, half-width) at arc length s from keyframes (s, offset, half-width)."""
    if s <= keys[0][0]:
        return keys[0][1:]
    for (s0, c0, w0), (s1, c1, w1) in zip(keys, keys[1:]):
        if s0 <= s <= s1 and s1 > s0:
            t = (s - s0) / (s1 - s0)
            if not sharp:
                t = 0.5 - 0.5 * math.cos(math.pi * t)
            return c0 + t * (c1 - c0), w0 + t * (w1 - w0)
    return keys[-1][1:]


def at(line, s):
    """Centre-line point and heading at arc length s (linear between samples)."""
    for (s0, x0, y0, h0), (s1, x1, y1, h1) in zip(line, line[1:]):
        if s <= s1:
            t = (s - s0) / (s1 - s0)
            return x0 + t * (x1 - x0), y0 + t * (y1 - y0), h0 + t * (h1 - h0)
    return line[-1][1:]


def walls(line, keys, sharp):
    length = line[-1][0]
    stations = sorted({round(s, 6) for s in [k for k, *_ in keys] + [q[0] for q in line] if 0.0 <= s <= length})
    upper, lower = [], []
    for s in stations:
        # At a keyframe shared by two entries (a step in the width) both sides get a vertex.
        values = [interp(keys, s, sharp)] + [(c, w) for k, c, w in keys if abs(k - s) < 1e-9]
        x, y, h = at(line, s)
        nx, ny = -math.sin(h), math.cos(h)
        seen = []
        for c, w in values[1:] or values:
            if (c, w) not in seen:
                seen.append((c, w))
        for c, w in seen:
            upper.append((x + nx * (c + w), y + ny * (c + w)))
            lower.append((x + nx * (c - w), y + ny * (c - w)))
    return upper, lower


def simplify(points):
    """Drops repeated vertices and vertices in line with their neighbours."""
    out = []
    for p in points:
        if out and math.dist(out[-1], p) < 1e-6:
            continue
        if len(out) >= 2:
            (ax, ay), (bx, by) = out[-2], out[-1]
            if (
                abs((bx - ax) * (p[1] - ay) - (by - ay) * (p[0] - ax)) < 1e-9
                and (bx - ax) * (p[0] - bx) + (by - ay) * (p[1] - by) > 0
            ):
                out[-1] = p
                continue
        out.append(p)
    return out


def fmt(points):
    return "[" + ", ".join(f"[{x:.4f}, {y:.4f}]" for x, y in points) + "]"


def neck(start, ramp, flat, width, open_width=0.6, offset=0.0, ramp_out=None, open_offset=0.0):
    """Keyframes of one narrowing: open until `start`, ramps in, `flat` m at `width`, ramps out."""
    ro = ramp if ramp_out is None else ramp_out
    a, b = start + ramp, start + ramp + flat
    return [(start, open_offset, open_width), (a, offset, width), (b, offset, width), (b + ro, open_offset, open_width)]


def pillar(shape, s0, s1, v0, v1):
    """A pillar inscribed in the box from s0 to s1 along the centre line and v0 to v1 across it
    (m, + left): its outline (s, v), counter-clockwise, closed. ``shape``: "box", "diamond" or
    "round" (16 vertices on the inscribed ellipse)."""
    sm, vm = (s0 + s1) / 2, (v0 + v1) / 2
    if shape == "box":
        pts = [(sm, v0), (s1, v0), (s1, v1), (s0, v1), (s0, v0)]
    elif shape == "diamond":
        pts = [(sm, v0), (s1, vm), (sm, v1), (s0, vm)]
    else:
        angles = [-math.pi / 2 + 2 * math.pi * k / 16 for k in range(16)]
        pts = [(sm + (s1 - s0) / 2 * math.cos(a), vm + (v1 - v0) / 2 * math.sin(a)) for a in angles]
    return pts + pts[:1]


def pillar_walls(line, pillars):
    """The pillars' outlines in the plane, each point at its arc length and offset."""
    out = []
    for outline in pillars:
        pts = []
        for s, v in outline:
            x, y, h = at(line, s)
            pts.append((x - math.sin(h) * v, y + math.cos(h) * v))
        out.append(pts)
    return out


def course(length, keys, sharp=True, bends=None, description="", start_s=0.5, exit_s=None, pillars=()):
    pieces = bends or [("straight", length)]
    total = sum(p[1] for p in pieces)
    assert abs(total - length) < 1e-9, (total, length)
    head = [(0.0, *keys[0][1:])] if keys[0][0] > 0 else []
    tail = [(length, *keys[-1][1:])] if keys[-1][0] < length else []
    return {
        "keys": head + keys + tail,
        "sharp": sharp,
        "pieces": pieces,
        "description": description,
        "start_s": start_s,
        "exit_s": length - 0.5 if exit_s is None else exit_s,
        "pillars": [pillar(*p) for p in pillars],
    }


DESIGNS = {
    "early_neck": course(6, neck(0.8, 0.3, 1.2, 0.35), description="a 0.70 m neck 0.3 m after the start"),
    "early_neck_tight": course(
        6, neck(0.7, 0.4, 1.0, 0.28), sharp=False, description="a 0.56 m neck right after the start, smooth walls"
    ),
    "late_neck": course(
        7, neck(4.6, 0.4, 2.0, 0.35)[:3], exit_s=6.5, description="a 0.70 m neck that runs on past the exit"
    ),
    "late_neck_tight": course(
        6,
        neck(4.4, 0.4, 0.9, 0.28),
        sharp=False,
        description="a 0.56 m neck ending right before the exit, smooth walls",
    ),
    "double_neck": course(
        8,
        neck(1.5, 0.4, 1.0, 0.32) + neck(4.2, 0.4, 1.0, 0.32),
        description="two 0.64 m necks with a 1.2 m chamber between",
    ),
    "double_neck_short_chamber": course(
        7,
        neck(1.5, 0.3, 0.8, 0.30) + neck(3.2, 0.3, 0.8, 0.30),
        sharp=False,
        description="two 0.60 m necks 0.6 m apart, smooth walls",
    ),
    "triple_neck": course(
        10,
        neck(1.5, 0.4, 0.8, 0.33) + neck(3.9, 0.4, 0.8, 0.28) + neck(6.3, 0.4, 0.8, 0.35),
        description="three necks (0.66, 0.56, 0.70 m) with chambers between",
    ),
    "triple_neck_narrow_chambers": course(
        9,
        neck(1.4, 0.4, 0.7, 0.30, open_width=0.6)[:3]
        + [
            (3.0, 0.0, 0.42),
            (3.6, 0.0, 0.42),
            (3.9, 0.0, 0.30),
            (4.6, 0.0, 0.30),
            (4.9, 0.0, 0.42),
            (5.5, 0.0, 0.42),
            (5.8, 0.0, 0.30),
            (6.5, 0.0, 0.30),
            (6.9, 0.0, 0.6),
        ],
        sharp=False,
        description="three 0.60 m necks whose chambers (0.84 m) are too narrow to open fully",
    ),
    "offset_neck_up": course(
        7,
        neck(2.0, 0.6, 1.2, 0.32, offset=0.15),
        sharp=False,
        description="a 0.64 m neck shifted 0.15 m up, smooth walls",
    ),
    "offset_neck_up_far": course(
        7,
        neck(2.0, 0.5, 1.0, 0.30, open_width=0.7, offset=0.35),
        description="a 0.60 m neck shifted 0.35 m up in a 1.4 m corridor",
    ),
    "offset_neck_down": course(
        7, neck(2.0, 0.6, 1.2, 0.32, offset=-0.15), description="a 0.64 m neck shifted 0.15 m down"
    ),
    "offset_neck_down_far": course(
        7,
        neck(2.0, 0.5, 1.0, 0.30, open_width=0.7, offset=-0.35),
        sharp=False,
        description="a 0.60 m neck shifted 0.35 m down in a 1.4 m corridor, smooth",
    ),
    "one_sided_upper": course(
        7,
        neck(2.0, 0.5, 1.5, 0.29, offset=-0.31),
        description="the upper wall alone comes down to 0.02 m below the centre line",
    ),
    "one_sided_lower": course(
        7,
        neck(2.0, 0.7, 1.2, 0.30, offset=0.30),
        sharp=False,
        description="the lower wall alone rises to the centre line, smooth",
    ),
    "slow_funnel": course(
        9, [(0.8, 0.0, 0.6), (6.0, 0.0, 0.28)], description="a 5.2 m funnel from 1.2 m down to 0.56 m, held to the exit"
    ),
    "slow_funnel_short": course(
        6,
        [(0.8, 0.0, 0.6), (3.6, 0.0, 0.32), (4.2, 0.0, 0.32), (4.8, 0.0, 0.6)],
        sharp=False,
        description="a 2.8 m funnel to 0.64 m that opens again",
    ),
    "s_bend": course(
        7,
        [(0.0, 0.0, 0.5)],
        bends=[("straight", 1.5), ("arc", 2.0, 30), ("arc", 2.0, -30), ("straight", 1.5)],
        sharp=False,
        description="an S-bend of ±30° in a 1.0 m corridor",
    ),
    "s_bend_neck": course(
        7,
        neck(2.6, 0.4, 1.4, 0.33, open_width=0.55),
        bends=[("straight", 1.4), ("arc", 2.0, 45), ("arc", 2.0, -45), ("straight", 1.6)],
        description="an S-bend of ±45° with a 0.66 m neck at its turn",
    ),
    "curve_45": course(
        7,
        neck(2.6, 0.4, 1.2, 0.32, open_width=0.5),
        bends=[("straight", 1.5), ("arc", 3.0, 45), ("straight", 2.5)],
        sharp=False,
        description="a 45° curve with a 0.64 m neck in it",
    ),
    "curve_90": course(
        7,
        [(0.0, 0.0, 0.55)],
        bends=[("straight", 1.5), ("arc", 3.5, 90), ("straight", 2.0)],
        description="a 90° curve of radius 2.2 m in a 1.1 m corridor",
    ),
    "long_neck": course(7, neck(1.8, 0.4, 2.5, 0.30), description="a 0.60 m neck 2.5 m long"),
    "long_neck_5m": course(
        10, neck(1.8, 0.6, 5.0, 0.33), sharp=False, description="a 0.66 m neck 5 m long, smooth walls"
    ),
    "wide_open": course(6, [(0.0, 0.0, 0.8)], description="a straight 1.6 m corridor"),
    "wide_open_2_5m": course(
        8,
        [(0.0, 0.0, 1.25)],
        bends=[("straight", 2.0), ("arc", 4.0, 20), ("straight", 2.0)],
        sharp=False,
        description="a 2.5 m corridor with a gentle 20° turn",
    ),
    "wide_into_neck": course(
        7, neck(2.0, 0.5, 1.2, 0.30, open_width=1.0), description="a 2.0 m corridor that closes to a 0.60 m neck"
    ),
    "theta_min_neck": course(
        6, neck(2.0, 0.5, 0.8, 0.255), description="a 0.51 m neck: theta within a few degrees of theta_min"
    ),
    "theta_min_neck_long": course(
        7, neck(2.0, 0.6, 2.0, 0.26), sharp=False, description="a 0.52 m neck 2 m long, smooth walls"
    ),
    "short_course": course(4, neck(1.4, 0.3, 0.9, 0.32), description="a 4 m course with a 0.64 m neck"),
    "long_course": course(
        15,
        neck(3.0, 0.5, 1.5, 0.30) + neck(9.5, 0.5, 1.5, 0.35, offset=0.1),
        sharp=False,
        bends=[("straight", 5.5), ("arc", 3.0, 25), ("arc", 3.0, -25), ("straight", 3.5)],
        description="a 15 m course: a neck, a double bend, an offset neck",
    ),
    "pillar_centre": course(
        7,
        [(0.0, 0.0, 0.8)],
        pillars=[("round", 2.5, 3.1, -0.25, 0.25)],
        description="a round pillar 0.5 m across on the centre line of a 1.6 m corridor: 0.55 m either side",
    ),
    "pillar_slalom": course(
        9,
        [(0.0, 0.0, 0.7)],
        sharp=False,
        pillars=[("box", 2.0, 3.0, -0.45, 0.12), ("round", 4.6, 5.4, -0.12, 0.45)],
        description="two islands in a 1.4 m corridor, passed left then right by 0.58 m ways (0.25 m the other side)",
    ),
}

PAPER = {
    "description": "the paper's gallery (Sec. 4.2): 1.2 m wide, a 0.6 m constriction from x = 2 to 3.4 m",
    "upper": [(-0.5, 0.6), (1.0, 0.6), (2.0, 0.3), (3.4, 0.3), (3.9, 0.6), (4.5, 0.6)],
    "centerline": [(-0.5, 0.0), (4.5, 0.0)],
    "start_s": 0.5,
    "exit_s": 4.4,
}


def write(name, description, upper, lower, centerline, start_s, exit_s, pillars=()):
    text = (
        f'name = "{name}"\ndescription = "{description}"\nstart_s = {start_s}\nexit_s = {exit_s}\n'
        f'centerline = {fmt(centerline)}\n\n[[walls]]\nsolid = "left"\npoints = {fmt(upper)}\n\n'
        f'[[walls]]\nsolid = "right"\npoints = {fmt(lower)}\n'
    )
    for outline in pillars:
        text += f'\n[[walls]]\nsolid = "left"\npoints = {fmt(outline)}\n'
    (HERE / f"{name}.toml").write_text(text)


def main():
    for name, d in DESIGNS.items():
        line = centre_line(d["pieces"])
        up, lo = walls(line, d["keys"], d["sharp"])
        cl = [(x, y) for _, x, y, _ in line]
        pillars = pillar_walls(line, d["pillars"])
        write(
            name,
            d["description"],
            simplify(up),
            simplify(lo),
            simplify(cl),
            d["start_s"],
            round(d["exit_s"], 4),
            pillars,
        )
    p = PAPER
    write(
        "paper",
        p["description"],
        p["upper"],
        [(x, -y) for x, y in p["upper"]],
        p["centerline"],
        p["start_s"],
        p["exit_s"],
    )
    print(f"wrote {len(DESIGNS) + 1} galleries to {HERE}")


if __name__ == "__main__":
    main()
