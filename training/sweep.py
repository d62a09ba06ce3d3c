#!/usr/bin/env python3
"""Sweep seeds and hyperparameters on Ray Tune: `python training/sweep.py --config configs/train/sweep.toml`.

The same as `vl-gym sweep`: each trial is a train + evaluate (see `vl_gym.lab.sweep`); `--address`
joins an existing cluster.
"""

import sys

from vl_gym.cli import main

if __name__ == "__main__":
    sys.exit(main(["sweep", *sys.argv[1:]]))
