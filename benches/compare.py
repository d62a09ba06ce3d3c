"""Throughput of the native vector env against gymnasium's SyncVectorEnv, side by side.

    python benches/compare.py [--num-envs 1024] [--seconds 3] [--json FILE]

Both run the same task with uniform random actions (pre-drawn, so sampling is not timed);
each rate is env steps per second (one env step = frame_skip simulator steps).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time

import vl_gym  # noqa: F401 - registers the env ids
from vl_gym.lab.bench import native, python_vectorised


def main(argv=None) -> dict:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--num-envs", type=int, default=1024)
    p.add_argument("--seconds", type=float, default=3.0, help="time per measurement")
    p.add_argument("--json", help="also write the results here")
    args = p.parse_args(argv)
    b = args.num_envs
    rows = {}
    for threads in (1, 2):
        rows[f"native vector env, {threads} thread(s)"] = native(b, threads, args.seconds)
    rows["gymnasium SyncVectorEnv"] = python_vectorised("sync", b, args.seconds)
    best = max(v for k, v in rows.items() if k.startswith("native"))
    result = {
        "num_envs": b,
        "machine": f"{platform.machine()} {os.cpu_count()} cores, "
        f"{platform.python_implementation()} {platform.python_version()}",
        "date": time.strftime("%Y-%m-%d"),
        "env_steps_per_s": rows,
        "simulator_steps_per_s_native": best * 10,
        "ratio_native_over_sync": best / rows["gymnasium SyncVectorEnv"],
    }
    for k, v in rows.items():
        print(f"{k:<36} {v:>12,.0f} env steps/s")
    print(f"native / SyncVectorEnv: {result['ratio_native_over_sync']:.1f}x  (B = {b})")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(result, f, indent=2)
    return result


if __name__ == "__main__":
    main()
