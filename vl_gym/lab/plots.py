"""Matplotlib figures in the spirit of the paper's: trajectories with link and linkage
snapshots (Figs. 12-14, 19-20, 23, 28), tracking errors (Figs. 15, 24), attitude and joint
angles desired vs real (Figs. 16-17, 25-26) and the communication comparison (Figs. 10, 21, 29);
and the lab's: the evaluation's, the robustness study's and a training run's learning curve.
Angles are plotted in degrees."""

from __future__ import annotations

import json
from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np

from ..scenarios import Trajectory

LINK_COLOURS = ["tab:blue", "tab:red", "tab:orange", "tab:purple", "tab:brown", "tab:pink"]


def pyplot():
    """``matplotlib.pyplot``, on the Agg backend (files, no window) unless an interactive one is
    already in use."""
    import matplotlib

    if matplotlib.get_backend().lower() not in ("agg", "module://matplotlib_inline.backend_inline"):
        try:
            matplotlib.use("Agg")
        except Exception:  # an interactive backend already in use: keep it
            pass
    import matplotlib.pyplot as plt

    return plt


def draw_walls(ax, walls: Iterable[Sequence[Sequence[float]]], lw: float = 3) -> None:
    """Draw gallery walls as thick grey polylines (``lw`` points)."""
    for w in walls:
        w = np.asarray(w)
        ax.plot(w[:, 0], w[:, 1], color="0.3", lw=lw, solid_capstyle="round")


def draw_formation(ax, tr: Trajectory, i: int, alpha: float = 1.0) -> None:
    """Draw sample ``i``: agents (dots), each link (coloured line) and the linkage frame (green arrow)."""
    p = tr.positions[i]
    for j, agents in enumerate(tr.links):
        q = p[agents]
        ax.plot(q[:, 0], q[:, 1], "-", color=LINK_COLOURS[j % len(LINK_COLOURS)], lw=1.5, alpha=alpha)
    ax.plot(p[:, 0], p[:, 1], "o", color="k", ms=3, alpha=alpha)
    x, y, psi = tr.pose_fitted[i]
    ax.annotate(
        "",
        xy=(x + 0.15 * np.cos(psi), y + 0.15 * np.sin(psi)),
        xytext=(x, y),
        arrowprops=dict(arrowstyle="->", color="tab:green", lw=1.5, alpha=alpha),
    )


def plot_trajectory(tr: Trajectory, ax=None, snapshots: int = 6):
    """Agent paths with formation snapshots and the gallery walls."""
    plt = pyplot()
    if ax is None:
        _, ax = plt.subplots(figsize=(8, 4.5))
    draw_walls(ax, tr.walls)
    for a in range(tr.positions.shape[1]):
        ax.plot(tr.positions[:, a, 0], tr.positions[:, a, 1], lw=0.6, color="0.6")
    for i in np.linspace(0, len(tr.t) - 1, snapshots).round().astype(int):
        draw_formation(ax, tr, i)
        ax.annotate(f"{tr.t[i]:.0f} s", tr.positions[i].max(axis=0), fontsize=7, color="0.3")
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(f"{tr.name}: trajectories (links coloured, linkage frame green)")
    return ax.figure


def plot_tracking(tr: Trajectory):
    """Max and mean agent-to-placeholder distance against time, log scale."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7, 3.5))
    floor = 1e-16
    ax.semilogy(tr.t, np.maximum(tr.tracking_max, floor), label="max over agents")
    ax.semilogy(tr.t, np.maximum(tr.tracking_mean, floor), label="mean over agents")
    tol = tr.config.get("metrics", {}).get("formation_tolerance_m", 1e-3)
    ax.axhline(tol, color="k", ls=":", lw=1, label=f"tolerance {tol:g} m")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("|p_i - p_i^d| (m)")
    ax.set_title(f"{tr.name}: tracking error")
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def plot_angles(tr: Trajectory):
    """Attitude psi and each joint angle: desired vs real (top) and their errors (bottom)."""
    plt = pyplot()
    nj = tr.theta_desired.shape[1]
    fig, axes = plt.subplots(2, 1 + nj, figsize=(4.2 * (1 + nj), 5.5), sharex=True, squeeze=False)
    psi_d = np.degrees(np.unwrap(tr.pose_desired[:, 2]))
    psi_r = np.degrees(np.unwrap(tr.pose_fitted[:, 2]))
    axes[0, 0].plot(tr.t, psi_d, label="desired")
    axes[0, 0].plot(tr.t, psi_r, "--", label="real (fitted)")
    axes[0, 0].set_ylabel("psi (deg)")
    axes[0, 0].set_title("linkage attitude")
    axes[1, 0].plot(tr.t, np.degrees(tr.attitude_error))
    axes[1, 0].set_ylabel("psi_r - psi_d (deg)")
    for j in range(nj):
        ax, ex = axes[0, 1 + j], axes[1, 1 + j]
        ax.plot(tr.t, np.degrees(tr.theta_desired[:, j]), label="theta_d")
        ax.plot(tr.t, np.degrees(tr.theta_real[:, j]), "--", label="theta_r")
        ax.set_title(f"joint {j + 1}")
        ax.set_ylabel("theta (deg)")
        ex.plot(tr.t, np.degrees(tr.theta_real[:, j] - tr.theta_desired[:, j]))
        ex.set_ylabel("theta_r - theta_d (deg)")
    for ax in axes[0]:
        ax.legend(fontsize=8)
    for ax in axes[1]:
        ax.set_xlabel("t (s)")
    fig.suptitle(f"{tr.name}: attitude and joint angles")
    fig.tight_layout()
    return fig


def plot_communication(trajs: Sequence[Trajectory]):
    """Bits per reconfiguration (linkage vs virtual structure) and largest per-server load."""
    plt = pyplot()
    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 3.8))
    names = [tr.name for tr in trajs]
    x = np.arange(len(trajs))
    vl = [tr.metrics["communication"]["bits_per_reconfig_linkage"] for tr in trajs]
    vs = [tr.metrics["communication"]["bits_per_reconfig_vs"] for tr in trajs]
    a.bar(x - 0.2, vl, 0.4, label="virtual linkage (k K)")
    a.bar(x + 0.2, vs, 0.4, label="virtual structure (3 K N)")
    a.set_ylabel("bits per reconfiguration")
    a.set_xticks(x, names, rotation=20, ha="right", fontsize=8)
    a.legend(fontsize=8)
    load = [tr.metrics["max_server_load"] for tr in trajs]
    b.bar(x, load, color="tab:green")
    b.set_ylabel("largest per-server load (agents)")
    b.set_xticks(x, names, rotation=20, ha="right", fontsize=8)
    fig.suptitle("communication: linkage vs virtual structure")
    fig.tight_layout()
    return fig


def plot_planners_on_gallery(runs: dict[str, Trajectory], every_m: float = 0.4):
    """Runs of one gallery by different planners (``{label: trajectory}``, e.g. Eqs. 13-15 and
    the learned planner) side by side: each one's footprints over the walls, coloured by the
    joint angle; then against time the joint angle (commanded solid, real dashed), the
    formation and tracking errors, and the formation's width across the corridor."""
    plt = pyplot()
    colours = dict(zip(runs, ["tab:red", "tab:green", "tab:blue", "tab:purple"]))
    trajs = {k: _footprint_dict(tr) for k, tr in runs.items()}
    norm = theta_norm(trajs.values())
    fig = plt.figure(figsize=(13, 3.2 * len(runs) + 3.4))
    grid = fig.add_gridspec(len(runs) + 1, 3, height_ratios=[1.0] * len(runs) + [1.15])
    for row, (label, tr) in enumerate(runs.items()):
        ax = fig.add_subplot(grid[row, :])
        draw_walls(ax, tr.walls)
        draw_footprints(ax, trajs[label], every_m=every_m, norm=norm)
        ax.set_aspect("equal")
        ax.autoscale_view()
        ax.set_title(f"{label}: the formation every {every_m:g} m", fontsize=9, color=colours[label])
        ax.set_ylabel("y (m)")
        theta_colorbar(fig, ax.inset_axes([1.01, 0.0, 0.012, 1.0]), norm)
    theta_ax, err_ax, cov_ax = (fig.add_subplot(grid[-1, i]) for i in range(3))
    for label, tr in runs.items():
        c = colours[label]
        theta_ax.plot(tr.t, np.degrees(tr.theta_desired[:, 0]), color=c, label=label)
        theta_ax.plot(tr.t, np.degrees(tr.theta_real[:, 0]), "--", color=c, lw=0.9)
        err_ax.semilogy(tr.t, np.maximum(tr.formation_error, 1e-16), color=c, label=f"{label}: formation")
        err_ax.semilogy(tr.t, np.maximum(tr.tracking_max, 1e-16), ":", color=c, label=f"{label}: tracking")
        cov_ax.plot(tr.t, tr.coverage, color=c, label=label)
    theta_ax.set(xlabel="t (s)", ylabel="θ₁ (deg)", title="joint angle (commanded, real dashed)")
    err_ax.set(xlabel="t (s)", ylabel="m", title="formation and tracking error")
    cov_ax.set(xlabel="t (s)", ylabel="m", title="width across the corridor")
    for ax in (theta_ax, err_ax, cov_ax):
        ax.legend(fontsize=7)
        ax.title.set_fontsize(9)
    fig.tight_layout()
    return fig


def _footprint_dict(tr: Trajectory) -> dict:
    """A scenario run as ``draw_footprints`` reads it."""
    radius = tr.config["agents"]["radius_m"]  # the config as run, every default filled in
    return {"positions": tr.positions, "theta": tr.theta_desired, "radius_m": radius, "links": tr.links}


def save_scenario_figures(tr: Trajectory, out_dir: str | Path) -> list[Path]:
    """Write the trajectory, tracking and angle figures of one run as PNGs; return their paths."""
    plt = pyplot()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for kind, make in (("trajectory", plot_trajectory), ("tracking", plot_tracking), ("angles", plot_angles)):
        fig = make(tr)
        path = out / f"{tr.name}_{kind}.png"
        fig.savefig(path, dpi=120)
        plt.close(fig)
        paths.append(path)
    return paths


PLANNER_COLOURS = {
    "learned": "tab:green",
    "paper": "tab:red",
    "geometric": "tab:blue",
    "centreline": "tab:orange",
    "oracle": "tab:purple",
}


def _path(ax, tr: dict, planner: str) -> None:
    """A planner's run: the formation's centroid path."""
    c = tr["positions"].mean(axis=1)
    ax.plot(c[:, 0], c[:, 1], lw=1.2, color=PLANNER_COLOURS.get(planner, "k"), label=planner)


# The formation's footprints (see draw_footprints): one colour per joint angle theta_1, from
# folded (theta_min) to straight (180 deg), the same on every panel and page.
FOOTPRINT_CMAP = "viridis"


def theta_norm(trajs: Iterable[dict]):
    """The colour scale of ``theta_1`` in degrees: from the least ``theta_min_deg`` of the
    trajectories (their least recorded angle if they lack it) to 180."""
    from matplotlib.colors import Normalize

    lows = [t["theta_min_deg"] if "theta_min_deg" in t else np.degrees(np.min(t["theta"][:, 0])) for t in trajs]
    return Normalize(min(min(lows, default=60.0), 179.0), 180.0)


def footprint_steps(positions: np.ndarray, every_m: float) -> np.ndarray:
    """The steps at which to draw the formation: the first, each at which the centroid has
    travelled another ``every_m`` metres, and the last (in place of a previous one less than
    ``every_m / 2`` before it). Spaced by distance, so a formation that stops is no smear."""
    c = np.asarray(positions).mean(axis=1)
    dist = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(c, axis=0), axis=1))])
    marks = np.searchsorted(dist, every_m * np.arange(1, int(dist[-1] // every_m) + 1))
    last = len(dist) - 1
    return np.unique([0, *(k for k in marks if dist[last] - dist[k] >= every_m / 2), last])


def draw_footprints(
    ax, traj: dict, radius: float | None = None, every_m: float = 0.75, cmap=FOOTPRINT_CMAP, norm=None, path=True
) -> np.ndarray:
    """Draw a recorded run's formation every ``every_m`` metres of travel (``footprint_steps``):
    each agent a disc of ``radius`` (default: the trajectory's ``radius_m``, the agents' true
    radius) and each link a line through its agents, all coloured by the joint angle theta_1 in
    degrees (``cmap``, ``norm``; default ``theta_norm([traj])``); the centroid's path in grey
    if ``path``; a red cross where the run ended if it failed (``success`` 0). ``traj`` is a
    trajectory dict of ``rollout.run_batch``: ``positions`` [T, N, 2], ``theta`` [T, joints]
    (rad), ``radius_m`` and ``links`` (each link's agents; if missing, one chain in agent
    order, which is right for the arrow linkages). Returns the steps drawn."""
    import matplotlib
    from matplotlib.collections import LineCollection, PatchCollection
    from matplotlib.patches import Circle

    pos = np.asarray(traj["positions"])
    radius = traj["radius_m"] if radius is None else radius
    links = traj.get("links") or [list(range(pos.shape[1]))]
    cmap = matplotlib.colormaps[cmap] if isinstance(cmap, str) else cmap
    norm = norm or theta_norm([traj])
    steps = footprint_steps(pos, every_m)
    if path:
        c = pos.mean(axis=1)
        ax.plot(c[:, 0], c[:, 1], color="0.55", lw=0.8, zorder=1)
    colours = cmap(norm(np.degrees(np.asarray(traj["theta"])[steps, 0])))
    pairs = [(a, b) for link in links for a, b in zip(link[:-1], link[1:])]
    segments = [pos[k][[a, b]] for k in steps for a, b in pairs]
    ax.add_collection(LineCollection(segments, colors=np.repeat(colours, len(pairs), axis=0), lw=1.5, zorder=2))
    discs = PatchCollection(
        [Circle(xy, radius) for k in steps for xy in pos[k]],
        facecolors=np.repeat(colours, pos.shape[1], axis=0),
        edgecolors="k",
        linewidths=0.3,
        zorder=3,
    )
    ax.add_collection(discs)
    if not traj.get("success", True):  # where a failed run ended
        ax.plot(*pos[-1].mean(axis=0), "x", color="tab:red", ms=8, mew=2, zorder=4)
    return steps


def theta_colorbar(fig, cax, norm, cmap=FOOTPRINT_CMAP):
    """The footprints' colour scale (``draw_footprints``) in the axes ``cax``, ticks every 30 deg."""
    from matplotlib.cm import ScalarMappable
    from matplotlib.ticker import MultipleLocator

    bar = fig.colorbar(ScalarMappable(norm, cmap), cax=cax, ticks=MultipleLocator(30))
    bar.set_label("joint angle θ₁ (deg)", fontsize=8)
    bar.ax.tick_params(labelsize=7)
    return bar


def _extent(traj: dict, pad: float = 0.08) -> tuple[float, float, float, float]:
    """x0, y0, x1, y1 (m) around a trajectory's walls and formation."""
    pts = np.concatenate([*map(np.asarray, traj["course"]["walls"]), np.asarray(traj["positions"]).reshape(-1, 2)])
    (x0, y0), (x1, y1) = pts.min(axis=0) - pad, pts.max(axis=0) + pad
    return x0, y0, x1, y1


def _outcome(traj: dict) -> str:
    """``12.3 s to the exit``, ``collision`` or ``time out``; empty if not recorded."""
    if "success" not in traj:
        return ""
    if traj["success"]:
        return f"{traj['time_to_exit_s']:.1f} s to the exit"
    return "collision" if traj["collided"] else "time out"


# Page layout of save_footprint_pages, in inches: a panel's title above it and tick labels
# below and left of it; a block's header; gaps between blocks; the page's margin, title and
# colour bar.
_TITLE, _TICKS_X, _TICKS_Y, _HEADER, _GAP, _MARGIN, _SUPTITLE, _BAR = 0.2, 0.3, 0.4, 0.28, 0.35, 0.25, 0.45, 1.0


def _block(header: str, panels, scale: float, width_in: float, block_in: float) -> dict:
    """A block's layout: its panels' extents, a cell per panel as large as the largest, and the
    fewest columns that keep the block within ``width_in`` by ``block_in`` (if none, the
    columns that overshoot the least)."""
    ext = [_extent(t) for _, t in panels]
    cw = _TICKS_Y + scale * max(x1 - x0 for x0, _, x1, _ in ext)
    ch = _TITLE + scale * max(y1 - y0 for _, y0, _, y1 in ext) + _TICKS_X
    top = _HEADER if header else 0.0
    n = len(panels)
    size = {c: (c * cw, top + -(-n // c) * ch) for c in range(1, n + 1)}
    fits = [c for c, (w, h) in size.items() if w <= width_in and h <= block_in]
    cols = fits[0] if fits else min(size, key=lambda c: max(size[c][0] / width_in, size[c][1] / block_in))
    return dict(header=header, panels=list(zip(panels, ext)), cols=cols, cw=cw, ch=ch, top=top, size=size[cols])


def _pack(sizes: Sequence[float], limit: float) -> list[list[int]]:
    """Consecutive runs of indices whose sizes, with a gap between each two, add up to at most
    ``limit`` (a larger one alone)."""
    runs: list[list[int]] = []
    total = 0.0
    for i, s in enumerate(sizes):
        if runs and total + _GAP + s <= limit:
            runs[-1].append(i)
            total += _GAP + s
        else:
            runs.append([i])
            total = s
    return runs


def save_footprint_pages(
    blocks: Sequence[tuple[str, Sequence[tuple[str, dict]]]],
    out: str | Path,
    stem: str,
    title: str = "",
    every_m: float = 0.75,
    scale: float = 0.9,
    width_in: float = 21.0,
    height_in: float = 28.0,
    block_in: float = 11.5,
    dpi: int = 110,
) -> list[Path]:
    """Pages of footprint panels (``draw_footprints``), every panel at the same ``scale``
    (inches per metre) so that discs, gaps and walls look alike on all, and one colour scale
    (``theta_norm``). ``blocks`` are ``(header, [(panel title, trajectory dict), ...])``: e.g. a
    gallery and a panel per planner, or a planner and its worst galleries. A block's panels
    stack in one column (so they share x) unless taller than ``block_in``, then in as few
    columns as fit; blocks go left to right in rows up to ``width_in`` wide and rows down pages
    up to ``height_in`` tall. Writes ``<stem>.png``, or ``<stem>_<k>.png`` for several pages;
    returns their paths."""
    plt = pyplot()
    out = Path(out)
    norm = theta_norm(t for _, panels in blocks for _, t in panels)
    laid = [_block(header, panels, scale, width_in, block_in) for header, panels in blocks]
    rows = [[laid[i] for i in run] for run in _pack([b["size"][0] for b in laid], width_in)]
    heights = [max(b["size"][1] for b in row) for row in rows]
    pages = [[(rows[i], heights[i]) for i in run] for run in _pack(heights, height_in)]
    paths = []
    for k, page in enumerate(pages, 1):
        content_w = max(sum(b["size"][0] for b in row) + _GAP * (len(row) - 1) for row, _ in page)
        W = 2 * _MARGIN + content_w + _BAR
        H = 2 * _MARGIN + _SUPTITLE + sum(h for _, h in page) + _GAP * (len(page) - 1)
        fig = plt.figure(figsize=(W, H))
        box = lambda x, y, w, h: [x / W, 1 - (y + h) / H, w / W, h / H]  # noqa: E731  (x, y: from the top left)
        top = _MARGIN + _SUPTITLE
        for row, h in page:
            left = _MARGIN
            for b in row:
                fig.text(left / W, 1 - top / H, b["header"], fontsize=10, weight="bold", va="top")
                for i, ((label, t), (x0, y0, x1, y1)) in enumerate(b["panels"]):
                    x = left + (i % b["cols"]) * b["cw"] + _TICKS_Y
                    y = top + b["top"] + (i // b["cols"]) * b["ch"] + _TITLE
                    ax = fig.add_axes(box(x, y, scale * (x1 - x0), scale * (y1 - y0)))
                    draw_walls(ax, t["course"]["walls"], lw=2)
                    draw_footprints(ax, t, every_m=every_m, norm=norm)
                    ax.set_xlim(x0, x1)
                    ax.set_ylim(y0, y1)
                    ax.set_aspect("equal")
                    ax.locator_params(nbins=6)  # few ticks: on 100 panels, they take the time
                    ax.tick_params(labelsize=6, length=2, pad=1)
                    ax.set_title(label, fontsize=8, loc="left", pad=2, y=1)  # y: no search for room
                left += b["size"][0] + _GAP
            top += h + _GAP
        bar = box(W - _MARGIN - 0.6 * _BAR, _MARGIN + _SUPTITLE, 0.15, min(4.0, H - 2 * _MARGIN - _SUPTITLE))
        theta_colorbar(fig, fig.add_axes(bar), norm)
        page_no = f"  (page {k} of {len(pages)})" if len(pages) > 1 else ""
        fig.text(_MARGIN / W, 1 - _MARGIN / H, title + page_no, fontsize=11, va="top")
        paths.append(out / (f"{stem}_{k}.png" if len(pages) > 1 else f"{stem}.png"))
        fig.savefig(paths[-1], dpi=dpi)
        plt.close(fig)
    return paths


def save_evaluation_figures(
    trajs: dict, by_family: dict, suite: list[str], planners: list[str], out: str | Path, every_m: float = 0.75
):
    """The evaluation's figures: every planner's centroid path through every suite gallery
    (``suite.png``) and its formation's footprints (``suite_footprints*.png``, a gallery a block
    and a planner a panel, a footprint every ``every_m`` metres), success per family, and the
    planners through the paper's gallery with their joint-angle schedules. ``trajs`` maps
    (gallery, planner) to a trajectory dict of ``rollout.run_batch``. Returns their paths."""
    plt = pyplot()
    out = Path(out)
    paths = []
    if suite:
        cols = 5
        rows = -(-len(suite) // cols)
        fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 2.6 * rows), squeeze=False)
        for ax, g in zip(axes.flat, suite):
            first = trajs.get((g, planners[0]))
            if first is not None:
                draw_walls(ax, first["course"]["walls"])
            for p in planners:
                if (g, p) in trajs:
                    _path(ax, trajs[(g, p)], p)
            ax.set_aspect("equal")
            ax.set_title(g, fontsize=8)
            ax.tick_params(labelsize=6)
        for ax in list(axes.flat)[len(suite) :]:
            ax.set_axis_off()
        axes.flat[0].legend(fontsize=6)
        fig.tight_layout()
        paths.append(out / "suite.png")
        fig.savefig(paths[-1], dpi=90)
        plt.close(fig)
        blocks = [
            (g, [(f"{p}: {_outcome(trajs[(g, p)])}", trajs[(g, p)]) for p in planners if (g, p) in trajs])
            for g in suite
        ]
        blocks = [b for b in blocks if b[1]]
        # Galleries of like height share rows and pages: less white space.
        blocks.sort(key=lambda b: round(_extent(b[1][0][1])[3] - _extent(b[1][0][1])[1], 1))
        title = f"Suite galleries: the formation every {every_m:g} m of travel, coloured by θ₁ (grey: centroid path)"
        paths += save_footprint_pages(blocks, out, "suite_footprints", title, every_m=every_m)
    fig, ax = plt.subplots(figsize=(7, 3.5))
    families = list(next(iter(by_family.values())))
    width = 0.8 / len(planners)
    for i, p in enumerate(planners):
        ys = [by_family[p][f]["success"] for f in families]
        err = np.array(
            [[y - by_family[p][f]["ci95"][0], by_family[p][f]["ci95"][1] - y] for y, f in zip(ys, families)]
        ).T
        ax.bar(np.arange(len(families)) + i * width, ys, width, yerr=err, label=p, color=PLANNER_COLOURS.get(p))
    ax.set_xticks(np.arange(len(families)) + 0.4 - width / 2, families)
    ax.set_ylabel("success rate (95 % CI)")
    ax.set_ylim(0, 1.05)
    ax.legend(fontsize=7, ncol=len(planners))
    ax.set_title("held-out random galleries, by family (all difficulties)")
    fig.tight_layout()
    paths.append(out / "success_by_family.png")
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)
    paper = [p for p in planners if ("paper", p) in trajs]
    if paper:
        panels = [(f"{p}: {_outcome(trajs[('paper', p)])}", trajs[("paper", p)]) for p in paper]
        title = "The paper's gallery: the formation every 0.4 m of travel, coloured by θ₁"
        paths += save_footprint_pages([("", panels)], out, "trajectories", title, every_m=0.4, scale=1.3, block_in=99)
        fig, ax = plt.subplots(figsize=(7, 3.5))
        for p in paper:
            th = np.degrees(trajs[("paper", p)]["theta"][:, 0])
            ax.plot(np.arange(len(th)) * 0.1, th, label=p, color=PLANNER_COLOURS.get(p))
        ax.set_xlabel("t (s)")
        ax.set_ylabel("theta_1 (deg)")
        ax.set_title("joint-angle schedules, the paper's gallery")
        ax.legend(fontsize=8)
        fig.tight_layout()
        paths.append(out / "theta.png")
        fig.savefig(paths[-1], dpi=110)
        plt.close(fig)
    return paths


def _by_severity(fig_title: str, faults: list[str], severities: Sequence[str], series: dict[str, dict], ylabel: str):
    """One panel per fault class: each series' value at nominal (0) and each severity."""
    plt = pyplot()
    cols = 4
    rows = -(-len(faults) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(3.2 * cols, 2.6 * rows), sharey=True, squeeze=False)
    x = np.arange(len(severities) + 1)
    for ax, fault in zip(axes.flat, faults):
        for name, values in series.items():
            ax.plot(x, [values["none/-"], *(values[f"{fault}/{s}"] for s in severities)], marker="o", label=name)
        ax.set_title(fault.replace("_", " "), fontsize=10)
        ax.set_xticks(x, ["none", *severities])
        ax.grid(alpha=0.3)
    for ax in axes[:, 0]:
        ax.set_ylabel(ylabel)
    for ax in list(axes.flat)[len(faults) :]:
        ax.axis("off")
    axes.flat[0].legend(fontsize=8)
    fig.suptitle(fig_title)
    fig.tight_layout()
    return fig


def save_robustness_figures(result: dict, faults: list[str], severities: Sequence[str], out: str | Path) -> list[str]:
    """The robustness study's figures: formation error of the linkage against the virtual
    structure, and suite success of each planner, against severity per fault class."""
    plt = pyplot()
    out = Path(out)
    figs = {
        "robustness_formation.png": _by_severity(
            "Formation error on the paper's gallery (largest after 2 s)",
            faults,
            severities,
            result["scenario"]["formation_error_m"],
            "formation error (m)",
        ),
        "robustness_success.png": _by_severity(
            "Success on the gallery suite", faults, severities, result["suite_success"], "success"
        ),
    }
    for name, fig in figs.items():
        fig.savefig(out / name, dpi=110)
        plt.close(fig)
    return list(figs)


def plot_learning_curve(run_dir: Path) -> Path | None:
    """``learning_curve.png``: training episode return and evaluation success against steps."""
    from stable_baselines3.common.monitor import get_monitor_files, load_results

    if not get_monitor_files(str(run_dir)):  # written by make_envs' VecMonitor
        return None
    episodes = load_results(str(run_dir))
    plt = pyplot()
    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 3.8))
    if len(episodes):
        r = episodes["r"].to_numpy()
        steps = np.cumsum(episodes["l"].to_numpy())  # episode lengths summed: env steps
        num_envs = json.loads((run_dir / "config.json").read_text())["num_envs"]
        k = max(1, len(r) // 100)
        smooth = np.convolve(r, np.ones(k) / k, mode="valid")
        a.plot(steps[k - 1 :], smooth)
        a.set_title(f"training episode return ({num_envs} envs, moving mean of {k})")
    a.set_xlabel("env steps")
    a.set_ylabel("return")
    imitation = run_dir / "imitation.json"
    rl_from = 0  # DAgger's env steps come first; RL's count on from them
    if imitation.exists():
        hist = json.loads(imitation.read_text())
        x = [h.get("env_steps", h["samples"]) for h in hist]
        b.plot(x, [h["success"] for h in hist], marker="s", color="tab:orange", label="imitation rollouts")
        held = [(xi, h["eval_success"]) for xi, h in zip(x, hist) if "eval_success" in h]
        b.plot(*zip(*held), marker="*", ms=9, color="tab:green", label="imitation, held out")
        rl_from = x[-1]
    evals = run_dir / "evaluations.npz"
    if evals.exists():
        d = np.load(evals)
        if "successes" in d and len(d["successes"]):
            steps = rl_from + d["timesteps"]
            b.plot(steps, d["successes"].mean(axis=1), marker="o", color="tab:green", ls="--", label="RL, held out")
            ret = b.twinx()
            ret.plot(steps, d["results"].mean(axis=1), marker=".", color="tab:blue")
            ret.set_ylabel("mean return (deterministic)", color="tab:blue")
    if b.lines:
        b.legend(fontsize=8, loc="lower right")
    b.set_ylim(-0.02, 1.02)
    for ax in (a, b):
        ax.ticklabel_format(axis="x", style="sci", scilimits=(0, 0))
    b.set_xlabel("env steps")
    b.set_ylabel("success rate", color="tab:green")
    b.set_title("success on held-out galleries: imitation, then RL")
    fig.tight_layout()
    path = run_dir / "learning_curve.png"
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
