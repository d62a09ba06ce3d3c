#!/usr/bin/env python3
"""Evaluate a trained policy against PaperSchedule and GeometricPlanner:
`python training/evaluate.py --model runs/ppo_gallery/model.zip`.

The evaluation lives in `vl_gym.evaluate` (also `vl-gym evaluate`).
"""

import sys

from vl_gym.evaluate import main

if __name__ == "__main__":
    sys.exit(main())
