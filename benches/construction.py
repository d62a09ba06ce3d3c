"""Construction time of envs over a gallery pool, for builds side by side.

Each DIR holds a ``vl_gym`` package (e.g. a copy of ``vl_gym/`` with another build's
``_core.abi3.so``); every measurement runs in a fresh process, the builds in alternating
rounds, and the medians are printed with their ratio to the first DIR's:

    .venv/bin/python benches/construction.py OLD_DIR NEW_DIR [--pool 8192] [--rounds 3]

Timed: ``env_spec`` (validates the config), ``GalleryVectorEnv(64)`` (the facade's constructor),
its first ``reset`` and, where the build has core planners, a ``GeometricPlanner`` of it.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys

CHILD = """
import json, sys, time
sys.path.insert(0, sys.argv[1])
import vl_gym
from vl_gym import GalleryVectorEnv, env_spec
gallery = "pool:" + sys.argv[2]
out = {}
config = vl_gym.build_env_config(None, gallery=gallery)
t = time.perf_counter(); env_spec(config); out["env_spec"] = time.perf_counter() - t
t = time.perf_counter(); env = GalleryVectorEnv(64, gallery=gallery); out["construct"] = time.perf_counter() - t
t = time.perf_counter(); env.reset(seed=0); out["first_reset"] = time.perf_counter() - t
out["construct+reset"] = out["construct"] + out["first_reset"]
try:
    from vl_gym import _core
    if hasattr(_core, "Planner"):
        from vl_gym.baselines import GeometricPlanner
        t = time.perf_counter(); GeometricPlanner(env); out["planner"] = time.perf_counter() - t
except ImportError:
    pass
print(json.dumps(out))
"""


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("dirs", nargs="+")
    p.add_argument("--pool", type=int, default=8192)
    p.add_argument("--rounds", type=int, default=3)
    a = p.parse_args()
    runs: dict[str, list[dict]] = {d: [] for d in a.dirs}
    for r in range(a.rounds):
        for d in a.dirs:
            res = subprocess.run([sys.executable, "-c", CHILD, d, str(a.pool)], capture_output=True, text=True)
            if res.returncode:
                sys.exit(f"{d}: {res.stderr}")
            runs[d].append(json.loads(res.stdout))
            print(f"round {r + 1}/{a.rounds} {d}: {runs[d][-1]}", file=sys.stderr)
    first = a.dirs[0]
    for key in ("env_spec", "construct", "first_reset", "construct+reset", "planner"):
        cells = []
        for d in a.dirs:
            vals = [x[key] for x in runs[d] if key in x]
            if not vals:
                cells.append(f"{d}: -")
                continue
            med = statistics.median(vals)
            base = [x[key] for x in runs[first] if key in x]
            ratio = f" ({med / statistics.median(base):.3f}x)" if base and d != first else ""
            cells.append(f"{d}: {med:.3f} s{ratio}")
        print(f"{key:16s} " + " | ".join(cells))


if __name__ == "__main__":
    main()
