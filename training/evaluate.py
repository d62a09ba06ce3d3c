#!/usr/bin/env python3
"""Evaluate a trained policy against PaperSchedule and GeometricPlanner:
`python training/evaluate.py --model runs/dagger_gallery/model.zip`.

The same as `vl-gym evaluate` (`--help` lists the flags); the evaluation is `vl_gym.lab.evaluate.evaluate`.
"""

import sys

from vl_gym.cli import main

if __name__ == "__main__":
    sys.exit(main(["evaluate", *sys.argv[1:]]))
