"""How smooth each map planner's actions are, as a student imitating it sees them: every
planner flies the same pool of random galleries of the default training generator (nominal,
the default run's env config), and per action entry the bench prints the mean change from one
env step to the next and the actions' spread (action units, [-1, 1]), with the success rate.
Jolting labels (a large change per step against the spread) are ones a student fitting its
observation cannot follow. ``--disturbed`` keeps the training run's disturbances (as DAgger
sees them); ``--margin`` and ``--centring`` set the oracle's ``margin_m`` and ``centring_weight``.

    .venv/bin/python benches/labels.py [--galleries 16] [--steps 300] [--disturbed] [--margin M] [--centring W]
"""

from __future__ import annotations

import argparse

import numpy as np

from vl_gym import GalleryVectorEnv
from vl_gym.baselines import CentreLinePlanner, GeometricPlanner, OraclePlanner
from vl_gym.config import read_config_file

PLANNERS = {"centreline": CentreLinePlanner, "geometric": GeometricPlanner, "oracle": OraclePlanner}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--galleries", type=int, default=16)
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--disturbed", action="store_true")
    ap.add_argument("--margin", type=float)
    ap.add_argument("--centring", type=float)
    args = ap.parse_args()
    env_cfg = read_config_file("configs/train/dagger_gallery.toml")["env"]
    for key in () if args.disturbed else ("disturbances", "randomize"):
        env_cfg.pop(key, None)
    random = {k: v for k, v in env_cfg["gallery"].items() if k != "kind"}
    env_cfg["gallery"] = {"kind": "pool", "size": args.galleries, "seed": 7, "random": random}
    for name, planner in PLANNERS.items():
        env = GalleryVectorEnv(num_envs=args.galleries, config=env_cfg)
        names = [a["name"] for a in env.interface["action"]]
        settings = {"margin_m": args.margin, "centring_weight": args.centring} if name == "oracle" else {}
        policy = planner(env, **{k: v for k, v in settings.items() if v is not None})
        obs, _ = env.reset(seed=3)
        acts, done, ok = [], 0, 0
        for _ in range(args.steps):
            a, _ = policy.predict(obs)
            acts.append(a)
            obs, _, term, trunc, info = env.step(a)
            ended = term | trunc
            done, ok = done + int(ended.sum()), ok + int(info["success"][ended].sum())
        a = np.stack(acts)
        change, spread = np.abs(np.diff(a, axis=0)).mean((0, 1)), a.reshape(-1, a.shape[-1]).std(0)
        cells = ", ".join(f"{n} {c:.3f}/{s:.3f}" for n, c, s in zip(names, change, spread))
        print(f"{name:10s} change/spread: {cells}; success {ok}/{done}")


if __name__ == "__main__":
    main()
