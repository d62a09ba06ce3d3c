"""Soak test: process memory stays flat over a long run and over many envs built and dropped.

    .venv/bin/python benches/soak.py [--steps 1e7] [--envs 256] [--builds 2000]
                                     [--out benches/soak.json] [--plot benches/soak.png] [--quick]

Phase (a): one native ``GalleryVectorEnv`` of ``--envs`` envs (default config: a new random
gallery every episode, collisions end episodes, NEXT_STEP autoreset) stepped with uniform
random actions in [-1, 1] (a pre-drawn pool, cycled) for ``--steps`` env steps in all.
Phase (b): ``--builds`` envs built, reset, stepped a few times, closed and deleted, vector
envs of 8 and single envs alternately. Process RSS (``VmRSS`` of /proc/self/status) is
sampled along the way; growth is the final RSS minus the RSS after a warm-up (the first 5 %
of each phase). The script exits 1 if either phase grows by more than its bound
(``BOUND_MIB``), or if (b) ends with more threads than it started with. ``--quick`` is a
smoke run with small counts (its bounds are not meaningful there).
"""

from __future__ import annotations

import argparse
import gc
import json
import os
import platform
import sys
import time

import numpy as np

import vl_gym

BOUND_MIB = {"a_long_run": 16.0, "b_build_drop": 32.0}
WARMUP = 0.05  # share of each phase before the baseline RSS is taken
SAMPLES = 200  # RSS samples per phase (about)


def proc_status(key: str) -> int:
    """An integer field of /proc/self/status (VmRSS is in kB)."""
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith(key + ":"):
                return int(line.split()[1])
    raise KeyError(key)


def rss_mib() -> float:
    return proc_status("VmRSS") / 1024.0


def summary(name: str, xs: list, rss: list, warm_index: int, unit: str, per: int) -> dict:
    """Per-phase figures from the samples (x, RSS MiB); warm_index is the baseline sample;
    the slope (least squares after warm-up) is in MiB per `per` x."""
    x, r = np.array(xs, float), np.array(rss)
    after = slice(warm_index, None)
    slope = np.polyfit(x[after], r[after], 1)[0] if len(x[after]) > 1 else 0.0
    growth = r[-1] - r[warm_index]
    return {
        "x_unit": unit,
        "samples": [{"x": int(a), "rss_mib": round(float(b), 3)} for a, b in zip(xs, rss)],
        "rss_mib_first_sample": round(float(r[0]), 3),
        "warmup_x": int(x[warm_index]),
        "rss_mib_after_warmup": round(float(r[warm_index]), 3),
        "rss_mib_max": round(float(r.max()), 3),
        "rss_mib_max_after_warmup": round(float(r[after].max()), 3),
        "rss_mib_final": round(float(r[-1]), 3),
        "growth_after_warmup_mib": round(float(growth), 3),
        f"slope_mib_per_{per}_x": round(float(slope * per), 4),
        "bound_mib": BOUND_MIB[name],
        "ok": bool(growth <= BOUND_MIB[name]),
    }


def long_run(num_envs: int, total_steps: int, seed: int = 0) -> dict:
    """Phase (a): one vector env stepped for total_steps env steps with autoreset."""
    env = vl_gym.GalleryVectorEnv(num_envs=num_envs)
    rng = np.random.default_rng(seed)
    pool = rng.uniform(-1, 1, (64, *env.action_space.shape)).astype(np.float32)
    batches = -(-total_steps // num_envs)  # ceil
    every = max(1, batches // SAMPLES)
    report = max(1, batches // 20)  # a progress line every ~5 %
    warm = max(1, int(batches * WARMUP))
    env.reset(seed=seed)
    xs, rss, episodes = [0], [rss_mib()], 0
    warm_index, warm_t = None, None
    t0 = time.perf_counter()
    for i in range(1, batches + 1):
        _, _, term, trunc, _ = env.step(pool[i % len(pool)])
        episodes += int(term.sum() + trunc.sum())
        if i % every == 0 or i == batches:
            xs.append(i * num_envs)
            rss.append(rss_mib())
        if warm_index is None and i >= warm and len(xs) > 1 and xs[-1] == i * num_envs:
            warm_index, warm_t = len(xs) - 1, time.perf_counter()
        if i % report == 0 or i == batches:
            dt = time.perf_counter() - t0
            print(
                f"  (a) {i * num_envs:>11,} env steps  {i * num_envs / dt:>9,.0f} env steps/s  "
                f"RSS {rss_mib():7.1f} MiB  episodes ended {episodes:,}",
                flush=True,
            )
    elapsed = time.perf_counter() - t0
    env.close()
    del env
    after = (xs[-1] - xs[warm_index]) / (time.perf_counter() - warm_t) if warm_t else 0.0
    out = summary("a_long_run", xs, rss, warm_index, "env steps", 10**6)
    out.update(
        num_envs=num_envs,
        env_steps=xs[-1],
        batch_steps=batches,
        episodes_ended=episodes,
        elapsed_s=round(elapsed, 2),
        env_steps_per_s=round(xs[-1] / elapsed, 1),
        env_steps_per_s_after_warmup=round(after, 1),
    )
    return out


def build_drop(builds: int, steps_each: int = 5, seed: int = 0) -> dict:
    """Phase (b): builds envs built, reset, stepped, closed and deleted, one after another."""
    rng = np.random.default_rng(seed)
    every = max(1, builds // SAMPLES)
    report = max(1, builds // 20)
    warm = max(1, int(builds * WARMUP))
    gc.collect()
    xs, rss, threads = [0], [rss_mib()], [proc_status("Threads")]
    warm_index, env_steps = None, 0
    t0 = time.perf_counter()
    for i in range(1, builds + 1):
        # Alternately a vector env of 8 (with its worker thread) and a single env.
        env = vl_gym.GalleryVectorEnv(num_envs=8) if i % 2 else vl_gym.GalleryEnv()
        env.reset(seed=seed + i)
        for _ in range(steps_each):
            env.step(rng.uniform(-1, 1, env.action_space.shape).astype(np.float32))
        env_steps += steps_each * getattr(env, "num_envs", 1)
        env.close()
        del env
        if i % every == 0 or i == builds:
            gc.collect()
            xs.append(i)
            rss.append(rss_mib())
            threads.append(proc_status("Threads"))
            if warm_index is None and i >= warm:
                warm_index = len(xs) - 1
        if i % report == 0 or i == builds:
            dt = time.perf_counter() - t0
            print(
                f"  (b) {i:>6,} envs built and dropped  {i / dt:7,.1f} envs/s  RSS {rss[-1]:7.1f} MiB  "
                f"threads {threads[-1]}",
                flush=True,
            )
    elapsed = time.perf_counter() - t0
    out = summary("b_build_drop", xs, rss, warm_index, "envs built", 1000)
    out.update(
        builds=builds,
        kinds="GalleryVectorEnv(num_envs=8) and GalleryEnv() alternately",
        steps_per_build=steps_each,
        elapsed_s=round(elapsed, 2),
        envs_per_s=round(builds / elapsed, 1),
        env_steps_per_s=round(env_steps / elapsed, 1),
        threads_first=threads[0],
        threads_max=max(threads),
        threads_final=threads[-1],
    )
    if threads[-1] > threads[0]:  # a worker thread not joined when its env was dropped
        out["ok"] = False
        out["threads_why"] = f"threads grew from {threads[0]} to {threads[-1]}"
    return out


def plot(result: dict, path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    for ax, key, title in (
        (axes[0], "a_long_run", f"(a) {result['a_long_run']['num_envs']} envs, autoreset"),
        (axes[1], "b_build_drop", "(b) envs built and dropped"),
    ):
        ph = result[key]
        x = [s["x"] for s in ph["samples"]]
        y = [s["rss_mib"] for s in ph["samples"]]
        ax.plot(x, y, lw=1.2)
        base = ph["rss_mib_after_warmup"]
        ax.axvline(ph["warmup_x"], color="grey", ls=":", lw=1, label="end of warm-up")
        ax.axhline(base + ph["bound_mib"], color="red", ls="--", lw=1, label=f"bound (+{ph['bound_mib']:g} MiB)")
        ax.set_xlabel(ph["x_unit"])
        ax.set_ylabel("RSS (MiB)")
        ax.set_title(f"{title}: growth {ph['growth_after_warmup_mib']:+.1f} MiB")
        ax.legend(loc="lower right", fontsize=8)
        ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    print(f"wrote {path}")


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--steps", type=float, default=1e7, help="env steps in phase (a)")
    p.add_argument("--envs", type=int, default=256, help="envs in phase (a)'s vector env")
    p.add_argument("--builds", type=int, default=2000, help="envs built and dropped in phase (b)")
    p.add_argument("--out", default="benches/soak.json")
    p.add_argument("--plot", default="benches/soak.png")
    p.add_argument("--quick", action="store_true", help="smoke run: 2e5 steps, 100 builds")
    args = p.parse_args(argv)
    if args.quick:
        args.steps, args.builds = min(args.steps, 2e5), min(args.builds, 100)

    print(f"(a) {args.envs} envs, {int(args.steps):,} env steps", flush=True)
    a = long_run(args.envs, int(args.steps))
    print(f"(b) {args.builds:,} envs built and dropped", flush=True)
    b = build_drop(args.builds)
    result = {
        "command": " ".join(["python benches/soak.py", *(sys.argv[1:] if argv is None else argv)]),
        "machine": f"{platform.machine()} {os.cpu_count()} cores, "
        f"{platform.python_implementation()} {platform.python_version()}",
        "date": time.strftime("%Y-%m-%d %H:%M"),
        "quick": args.quick,
        "growth": "final RSS minus RSS after warm-up (the first 5 % of the phase)",
        "a_long_run": a,
        "b_build_drop": b,
    }
    with open(args.out, "w") as f:
        json.dump(result, f, indent=1)
    print(f"wrote {args.out}")
    if args.plot:
        plot(result, args.plot)

    failed = False
    for key, ph in (("a_long_run", a), ("b_build_drop", b)):
        print(
            f"{key}: RSS {ph['rss_mib_after_warmup']:.1f} MiB after warm-up -> {ph['rss_mib_final']:.1f} final "
            f"(max {ph['rss_mib_max']:.1f}), growth {ph['growth_after_warmup_mib']:+.2f} MiB, "
            f"bound {ph['bound_mib']:g} MiB, {ph['env_steps_per_s']:,.0f} env steps/s"
        )
        if not ph["ok"]:
            failed = True
            if ph["growth_after_warmup_mib"] > ph["bound_mib"]:
                print(
                    f"FAIL {key}: RSS grew {ph['growth_after_warmup_mib']:.2f} MiB after warm-up, "
                    f"more than the {ph['bound_mib']:g} MiB bound",
                    file=sys.stderr,
                )
            if "threads_why" in ph:
                print(f"FAIL {key}: {ph['threads_why']}", file=sys.stderr)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
