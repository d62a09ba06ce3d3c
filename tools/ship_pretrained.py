"""Ship a trained run as the package's pretrained policy (``vl_gym.load_pretrained()``).

    .venv/bin/python tools/ship_pretrained.py runs/dagger_gallery [--name dagger_gallery]

Copies the run's ``model.zip``, ``vecnormalize.pkl`` and
``config.json`` into ``vl_gym/pretrained/NAME/``, exports ``policy.onnx`` and writes
``provenance.json``: the training config and seed, the commit the package was at, the run's
``evaluation.json`` headline (``vl-gym evaluate --model RUN/model.zip`` first) and the suite
successes of the exported graph on the current env, which ``tests/python/test_pretrained.py``
holds it to.
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
from pathlib import Path

import vl_gym
from vl_gym.config import DEFAULT_RUN
from vl_gym.lab.evaluate import suite_successes
from vl_gym.lab.export import export
from vl_gym.policy import PRETRAINED


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", type=Path, help="a run folder of vl-gym train, evaluated (evaluation.json)")
    parser.add_argument("--name", default=DEFAULT_RUN)
    parser.add_argument("--commit", help="the commit the run was trained at (default: this checkout's HEAD)")
    args = parser.parse_args()
    evaluation = json.loads((args.run / "evaluation.json").read_text())
    out = PRETRAINED / args.name
    out.mkdir(parents=True, exist_ok=True)
    for f in ("model.zip", "vecnormalize.pkl", "config.json"):
        shutil.copy(args.run / f, out / f)
    report = export(out / "model.zip", out / "policy.onnx")
    config = json.loads((out / "config.json").read_text())
    runner = vl_gym.OnnxPolicy(out / "policy.onnx")
    suite = suite_successes(runner, runner.env_config)
    head = ["git", "rev-parse", "--short", "HEAD"]
    commit = args.commit or subprocess.run(head, capture_output=True, text=True, check=True).stdout.strip()
    provenance = {
        "name": args.name,
        "run": f"{args.run.parent.name}/{args.run.name}",
        "seed": config["seed"],
        "commit": commit,
        "vl_gym_version": vl_gym.__version__,
        "train_config": config,
        "evaluation": {k: evaluation[k] for k in ("suite", "random", "paper", "time_to_exit_vs_bound", "n_random")},
        "export": report | {"out": "policy.onnx"},
        "onnx_suite_successes": sum(suite.values()),
        "onnx_suite_failures": [n for n, ok in suite.items() if not ok],
    }
    (out / "provenance.json").write_text(json.dumps(provenance, indent=1))
    sizes = {p.name: p.stat().st_size for p in out.iterdir()}
    print(f"shipped {out}: suite {sum(suite.values())}/{len(suite)} (exported graph), files {sizes}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
