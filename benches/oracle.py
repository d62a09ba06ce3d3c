"""The search-based oracle against the map heuristic and GeometricPlanner, nominally, with the
default training run's env config: success on the suite and on random galleries of every
family at difficulties 0, 0.5 and 1 (seeds from 3,000,000 up, disjoint from training's and the
evaluation's), time to exit against the time bound, coverage across the corridor, and
the oracle's planning time per gallery; with ``--adversarial N``, also N certified mutants of
the suite's and random galleries (``vl_gym.lab.adversarial``). For every gallery the oracle
fails, the certificate's verdict and margin there.

    .venv/bin/python benches/oracle.py [--per-stratum 10] [--adversarial 0] [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

import vl_gym
import vl_gym.config
from vl_gym.baselines import CentreLinePlanner, GeometricPlanner, OraclePlanner
from vl_gym.config import read_config_file
from vl_gym.lab.adversarial import certified_mutants
from vl_gym.lab.rollout import run_batch

SEED = 3_000_000
FAMILIES = list(vl_gym.config.FAMILIES)
PLANNERS = {"oracle": OraclePlanner, "centreline": CentreLinePlanner, "geometric": GeometricPlanner}


def galleries(per_stratum: int) -> dict[str, list]:
    suite = [(f"suite:{n}", SEED) for n in vl_gym.suite_galleries()]
    random = []
    for i, fam in enumerate(FAMILIES):
        for j, d in enumerate((0.0, 0.5, 1.0)):
            cfg = {"kind": "random", "difficulty": d, "families": {f: float(f == fam) for f in FAMILIES}}
            random += [(cfg, SEED + 1000 * (3 * i + j) + k) for k in range(per_stratum)]
    return {"suite": suite, "random": random}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--per-stratum", type=int, default=10)
    ap.add_argument("--adversarial", type=int, default=0)
    ap.add_argument("--json")
    args = ap.parse_args()
    env = read_config_file("configs/train/dagger_gallery.toml")["env"]
    for key in ("disturbances", "randomize", "gallery"):
        env.pop(key, None)
    out: dict = {}
    sets = galleries(args.per_stratum)
    margins = {}
    if args.adversarial:
        t = time.perf_counter()
        mutants, tried = certified_mutants(args.adversarial, env, list(vl_gym.suite_galleries()), log=lambda *_: None)
        sets["adversarial"] = [(m["gallery"], SEED) for m in mutants]
        margins = {i: m["margin_m"] for i, m in enumerate(mutants)}
        print(f"adversarial: {len(mutants)} certified of {tried} mutants ({time.perf_counter() - t:.0f} s)", flush=True)
    for set_name, gal in sets.items():
        for name, planner in PLANNERS.items():
            t = time.perf_counter()
            rows, _ = run_batch(planner, env, 0, len(gal), galleries=gal)
            wall = time.perf_counter() - t
            ok = np.array([r["success"] for r in rows])
            res = {
                "n": len(rows),
                "success": float(ok.mean()),
                "time_over_bound": float(np.nanmean([r["time_to_exit_s"] / r["bound_s"] for r in rows])),
                "coverage_m": float(np.mean([r["coverage_m"] for r in rows])),
                "seconds": wall,
            }
            if name == "oracle":
                failed = []
                for i in np.flatnonzero(ok < 1):
                    g, seed = gal[i]
                    if set_name == "adversarial":  # certified when kept
                        failed.append({"gallery": g, "passable": True, "margin_m": margins[i]})
                        continue
                    cert = vl_gym.check_gallery(g, seed=seed, sensing=env["sensing"])
                    failed.append(
                        {"gallery": g, "seed": seed, "passable": cert["passable"], "margin_m": cert["margin_m"]}
                    )
                res["failed"] = failed
            out[f"{set_name}/{name}"] = res
            print(
                f"{set_name:6s} {name:10s} success {res['success']:.3f} of {res['n']}  time/bound "
                f"{res['time_over_bound']:.3f}  coverage {res['coverage_m']:.3f} m  ({wall:.0f} s)",
                flush=True,
            )
            for f in res.get("failed", []):
                print(f"    failed: {f}", flush=True)
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=1)


if __name__ == "__main__":
    main()
