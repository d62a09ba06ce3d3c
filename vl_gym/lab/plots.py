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


def draw_walls(ax, walls: Iterable[Sequence[Sequence[float]]]) -> None:
    """Draw gallery walls as thick grey polylines."""
    for w in walls:
        w = np.asarray(w)
        ax.plot(w[:, 0], w[:, 1], color="0.3", lw=3, solid_capstyle="round")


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


def _path(ax, tr: dict, planner: str, snapshots: int = 0) -> None:
    """A planner's run: the formation's centroid path (and a few snapshots of the agents)."""
    pos = tr["positions"]
    c = pos.mean(axis=1)
    ax.plot(c[:, 0], c[:, 1], lw=1.2, color=PLANNER_COLOURS.get(planner, "k"), label=planner)
    for k in np.linspace(0, len(pos) - 1, snapshots).round().astype(int) if snapshots else []:
        ax.plot(pos[k, :, 0], pos[k, :, 1], "o-", ms=2, lw=0.8, color=PLANNER_COLOURS.get(planner, "k"))


def save_evaluation_figures(trajs: dict, by_family: dict, suite: list[str], planners: list[str], out: str | Path):
    """The evaluation's figures: every planner through every suite gallery, success per family,
    and the planners through the paper's gallery with their joint-angle schedules. Returns
    their paths."""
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
        fig, axes = plt.subplots(len(paper), 1, figsize=(7, 2.2 * len(paper)), squeeze=False)
        for ax, p in zip(axes[:, 0], paper):
            draw_walls(ax, trajs[("paper", p)]["course"]["walls"])
            _path(ax, trajs[("paper", p)], p, snapshots=5)
            ax.set_aspect("equal")
            ax.set_title(f"{p}: the paper's gallery", fontsize=8)
        fig.tight_layout()
        paths.append(out / "trajectories.png")
        fig.savefig(paths[-1], dpi=110)
        plt.close(fig)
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
    if imitation.exists():  # DAgger's steps come first; RL's count on from them
        hist = json.loads(imitation.read_text())
        x = [h["samples"] for h in hist]
        b.plot(x, [h["success"] for h in hist], marker="s", color="tab:orange", label="imitation rollouts")
        b.plot(x[-1], hist[-1]["eval_success"], marker="*", ms=12, color="tab:green", ls="", label="after imitation")
    evals = run_dir / "evaluations.npz"
    if evals.exists():
        d = np.load(evals)
        if "successes" in d and len(d["successes"]):
            b.plot(d["timesteps"], d["successes"].mean(axis=1), marker="o", color="tab:green", label="RL, held out")
            ret = b.twinx()
            ret.plot(d["timesteps"], d["results"].mean(axis=1), marker=".", color="tab:blue")
            ret.set_ylabel("mean return (deterministic)", color="tab:blue")
    if b.lines:
        b.legend(fontsize=8, loc="lower right")
    b.set_ylim(-0.02, 1.02)
    for ax in (a, b):
        ax.ticklabel_format(axis="x", style="sci", scilimits=(0, 0))
    b.set_xlabel("env steps")
    b.set_ylabel("success rate", color="tab:green")
    b.set_title("success: imitation rollouts, then held-out galleries")
    fig.tight_layout()
    path = run_dir / "learning_curve.png"
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
