"""``vl-gym train``: train a gallery policy with stable-baselines3 (see :mod:`vl_gym.lab.train`)."""

from __future__ import annotations

from pathlib import Path

from .paths import output_dir


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "train",
        help="train a policy (vl-gym train --help)",
        description="Train a gallery policy with stable-baselines3.",
    )
    p.add_argument("--config", default="configs/train/dagger_gallery.toml", help="training config (TOML or JSON)")
    p.add_argument("--name", help="run name (default: the config's); output in runs/<name>/")
    p.add_argument("--timesteps", type=int, dest="total_timesteps", help="override total_timesteps")
    p.add_argument("--seed", type=int, help="override the seed")
    p.add_argument("--runs-dir", dest="runs_dir", help="override the runs directory (created if missing)")
    p.add_argument("--resume", help="checkpoint (model_*.zip) to continue from")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..lab.train import check_checkpoint, train
    from ..lab.train_config import load_train_config

    cfg = load_train_config(
        args.config, name=args.name, total_timesteps=args.total_timesteps, seed=args.seed, runs_dir=args.runs_dir
    )
    if args.resume:  # before the run folder is made
        check_checkpoint(cfg, args.resume)
    output_dir("runs_dir", Path(cfg.runs_dir) / cfg.name)
    train(cfg, resume=args.resume, progress=not args.no_progress)
    return 0
