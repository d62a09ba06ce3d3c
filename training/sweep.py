#!/usr/bin/env python3
"""Sweep seeds and hyperparameters on Ray Tune: `python training/sweep.py --config configs/train/sweep.toml`.

Each trial is a train + evaluate (see `vl_gym.sweep`); `--address` joins an existing cluster.
"""

import sys

from vl_gym.sweep import main

if __name__ == "__main__":
    sys.exit(main())
