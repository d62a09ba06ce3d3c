#!/usr/bin/env python3
"""Train a gallery policy: `python training/train.py --config configs/train/ppo_gallery.toml`.

The training loop lives in `vl_gym.train` (also `vl-gym train`); edit the TOML config to change
the algorithm, hyperparameters or environment, or build on `vl_gym.train.train(cfg)` here.
"""

import sys

from vl_gym.train import main

if __name__ == "__main__":
    sys.exit(main())
