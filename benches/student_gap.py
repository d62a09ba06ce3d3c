"""The default run's student against its teacher: variants of configs/train/dagger_gallery.toml
trained with seed 0 and flown nominally on a tuning set — the suite's galleries, 60 random
galleries (seeds 5,000,000 up) and 100 certified mutants of the "adversarial" streams of seed 7
(the evaluation's mutants are seed 0's, so this set tunes nothing `vl-gym evaluate` reports) —
with CentreLinePlanner (the teacher), GeometricPlanner and the rule-then-search oracle beside
them; then, on four suite galleries, the student's mean action along its own flight against the
teacher's label for the same observations. For a variant with another generator, first its teacher's success there.

    .venv/bin/python benches/student_gap.py [--variants default,relu,...] [--runs-dir runs/gap]
"""

from __future__ import annotations

import argparse
import copy
from functools import partial
from pathlib import Path

import numpy as np

from vl_gym.baselines import CentreLinePlanner, GeometricPlanner, OraclePlanner
from vl_gym.lab import adversarial
from vl_gym.lab.evaluate import EVAL_SEED, LearnedPolicy, nominal, suite_galleries
from vl_gym.lab.rollout import run_batch
from vl_gym.lab.train import train
from vl_gym.lab.train_config import load_train_config
from vl_gym.sb3 import GallerySB3VecEnv

BASE = Path(__file__).parent.parent / "configs" / "train" / "dagger_gallery.toml"
KNOBS = {"short_ramp_prob": 0.5, "blade_prob": 0.3, "wide_hall_prob": 0.2, "max_sections": 2}
# Each variant: imitation overrides, gallery overrides, policy_kwargs overrides, stations added
# behind the tail, and whether to train without the default run's disturbances.
VARIANTS = {
    "default": ({}, {}, {}, [], False),
    "relu": ({}, {}, {"activation_fn": "relu"}, [], False),
    "relu_epochs60": ({"epochs": 60}, {}, {"activation_fn": "relu"}, [], False),
    "tail_stations": ({}, {}, {}, [-0.8, -0.6], False),
    "coverage_knobs": ({}, KNOBS, {}, [], False),
    "noise_0.3": ({"noise_std": 0.3}, {}, {}, [], False),
    "noise_0": ({"noise_std": 0.0}, {}, {}, [], False),
    "no_disturbances": ({}, {}, {}, [], True),
    "no_mutants": ({"mutant_share": 0.0}, {}, {}, [], False),
    "margin_0.025": ({"margin_m": 0.025, "mutant_share": 0.0}, {}, {}, [], False),
    "margin_0.025_mutants_0.6": ({"margin_m": 0.025, "mutant_share": 0.6}, {}, {}, [], False),
    "margin_0.055": ({"margin_m": 0.055, "mutant_share": 0.0}, {}, {}, [], False),
    "rule_then_search": ({"teacher": "rule_then_search"}, {}, {}, [], False),
    "rule_then_search_mutants_0.5": ({"teacher": "rule_then_search", "mutant_share": 0.5}, {}, {}, [], False),
    "replay_0.5": ({"replay_failures": 0.5}, {}, {}, [], False),
    "replay_0.5_mutants_0.5": ({"replay_failures": 0.5, "mutant_share": 0.5}, {}, {}, [], False),
    "epochs_60": ({"epochs": 60}, {}, {}, [], False),
    "epochs_20": ({"epochs": 20}, {}, {}, [], False),
    "epochs_15": ({"epochs": 15}, {}, {}, [], False),
    "net_512": ({}, {}, {"net_arch": [512, 512]}, [], False),
    "sweep_0.02": ({}, {}, {}, [], False),
    "lead_0.3": ({"lead_m": 0.3}, {}, {}, [], False),
    "stations": ({}, {}, {"features_extractor_class": "stations"}, [], False),
    "stations_32": (
        {},
        {},
        {"features_extractor_class": "stations", "features_extractor_kwargs": {"hidden": 32}},
        [],
        False,
    ),
    "stations_1x32": (
        {},
        {},
        {"features_extractor_class": "stations", "features_extractor_kwargs": {"hidden": 32, "layers": 1}},
        [],
        False,
    ),
    "stations_32_relu": (
        {},
        {},
        {"features_extractor_class": "stations", "features_extractor_kwargs": {"hidden": 32, "activation": "relu"}},
        [],
        False,
    ),
    "stations_32_head_128": (
        {},
        {},
        {"net_arch": [128, 128], "features_extractor_class": "stations", "features_extractor_kwargs": {"hidden": 32}},
        [],
        False,
    ),
    "stations_1x32_epochs_15": (
        {"epochs": 15},
        {},
        {"features_extractor_class": "stations", "features_extractor_kwargs": {"hidden": 32, "layers": 1}},
        [],
        False,
    ),
}
# Sensing keys a variant sets (`sensing.sweep_m`: every station reads the run free up to the next).
SENSING = {"sweep_0.02": {"sweep_m": 0.02}}
PROBED = ("long_neck", "slow_funnel", "wide_open", "theta_min_neck_long")


def variant_config(name: str, runs_dir: str):
    imitation, gallery, policy, behind, undisturbed = VARIANTS[name]
    base = load_train_config(BASE)
    env = copy.deepcopy(base.env)
    if undisturbed:
        env = {k: v for k, v in env.items() if k not in ("disturbances", "randomize")}
    env["gallery"] = {**env["gallery"], **gallery}
    env["sensing"]["stations_m"] = behind + env["sensing"]["stations_m"]
    env["sensing"].update(SENSING.get(name, {}))
    algo = copy.deepcopy(base.algo_kwargs)
    algo["policy_kwargs"] = {**algo.get("policy_kwargs", {}), **policy}
    return load_train_config(BASE, name=name, runs_dir=runs_dir, imitation=imitation, env=env, algo_kwargs=algo)


def tuning_set(env: dict) -> list[tuple[object, int]]:
    names = list(suite_galleries())
    mutants, _ = adversarial.certified_mutants(100, env, names, seed=7)
    galleries = [(f"suite:{n}", EVAL_SEED) for n in names]
    galleries += [({"kind": "random", "difficulty": d}, 5_000_000 + i) for i, d in enumerate(np.tile([0, 0.5, 1], 20))]
    return galleries + [(m["gallery"], EVAL_SEED) for m in mutants]


def score(make, env: dict, galleries) -> str:
    rows, _ = run_batch(make, {"config": env}, EVAL_SEED, len(galleries), galleries=galleries)
    k = sum(isinstance(g, str) for g, _ in galleries)  # the suite's, then 60 random
    parts = {"suite": rows[:k], "random": rows[k : k + 60], "mutants": rows[k + 60 :]}
    cells = [f"{np.mean([r['success'] for r in part]):.3f}" for part in parts.values()]
    ratio = np.mean([r["time_to_exit_s"] / r["bound_s"] for r in rows[: k + 60] if r["success"]])
    return " | ".join([*cells, f"{ratio:.3f}"])


def teacher_on_generator(cfg) -> float:
    """CentreLinePlanner's success, nominally, on 100 galleries of the variant's training
    generator (difficulties 0.25 to 1, seeds 6,000,000 up)."""
    gallery = {k: v for k, v in cfg.env["gallery"].items() if k not in ("difficulty", "difficulty_max")}
    ds = np.tile([0.25, 0.5, 0.75, 1.0], 25)
    galleries = [({**gallery, "difficulty": d}, 6_000_000 + i) for i, d in enumerate(ds)]
    rows, _ = run_batch(CentreLinePlanner, {"config": nominal(cfg.env)}, 0, len(galleries), galleries=galleries)
    return float(np.mean([r["success"] for r in rows]))


def labels_along(policy: LearnedPolicy, env: dict, gallery: str) -> tuple[np.ndarray, np.ndarray]:
    """The student's actions along its own flight of ``gallery`` and the teacher's for the same observations."""
    venv = GallerySB3VecEnv(1, gallery=f"suite:{gallery}", **env)
    teacher = CentreLinePlanner(venv)
    obs, mine, theirs = venv.reset(), [], []
    for _ in range(1000):
        act = np.clip(policy.predict(obs)[0], -1, 1).astype(np.float32)
        mine.append(act[0])
        theirs.append(teacher.predict(obs)[0][0])
        obs, _, done, _ = venv.step(act)
        if done[0]:
            break
    return np.mean(mine, axis=0), np.mean(theirs, axis=0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--variants", default=",".join(VARIANTS), help=f"comma-separated, of {', '.join(VARIANTS)}")
    ap.add_argument("--runs-dir", default="runs/gap")
    args = ap.parse_args()
    names = args.variants.split(",")
    unknown = [n for n in names if n not in VARIANTS]
    if unknown:
        ap.error(f"--variants: unknown {unknown}; expected some of {list(VARIANTS)}")
    print("| planner | suite | random (60) | mutants (100) | time / bound (suite, random) |")
    print("|---|---:|---:|---:|---:|")
    sets: dict[str, list] = {}  # by the env config's stations: the mutants are certified for it
    for name in names:
        cfg = variant_config(name, args.runs_dir)
        env = nominal(cfg.env)
        key = str(env)
        if key not in sets:
            sets[key] = tuning_set(env)
            rule_first = partial(OraclePlanner, margin_m=0.045, rule_first={"margin_m": 0.045})
            for planner, make in (
                ("CentreLinePlanner", CentreLinePlanner),
                ("GeometricPlanner", GeometricPlanner),
                ("OraclePlanner, rule first at 4.5 cm (the `rule_then_search` teacher)", rule_first),
            ):
                print(f"| {planner} | {score(make, env, sets[key])} |", flush=True)
        if VARIANTS[name][1]:  # another generator: can the teacher pass its galleries?
            print(f"    CentreLinePlanner on its training generator: {teacher_on_generator(cfg):.2f}", flush=True)
        policy = LearnedPolicy(train(cfg, progress=False) / "model.zip")
        print(f"| student, {name} | {score(lambda _env: policy, env, sets[key])} |", flush=True)
        for gallery in PROBED:
            mine, theirs = labels_along(policy, env, gallery)
            print(f"    {gallery}: student {np.round(mine, 2)}, teacher's labels {np.round(theirs, 2)}", flush=True)


if __name__ == "__main__":
    main()
