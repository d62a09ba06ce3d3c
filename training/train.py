#!/usr/bin/env python3
"""Train a gallery policy: `python training/train.py --config configs/train/dagger_gallery.toml`.

The same as `vl-gym train` (`--help` lists the flags). Edit the TOML config to change the
algorithm, hyperparameters or environment, or build on the library here:

    from vl_gym.lab.train import train
    from vl_gym.lab.train_config import load_train_config
    cfg = load_train_config("configs/train/dagger_gallery.toml", total_timesteps=100_000)
    cfg.algo_kwargs["learning_rate"] = 1e-4
    train(cfg)
"""

import sys

from vl_gym.cli import main

if __name__ == "__main__":
    sys.exit(main(["train", *sys.argv[1:]]))
