"""``vl-gym train``: train a gallery policy with stable-baselines3 (see :mod:`vl_gym.lab.train`)."""

from __future__ import annotations

from pathlib import Path

from .paths import output_dir

DEFAULT_CONFIG = "configs/train/dagger_gallery.toml"


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "train",
        help="train a policy (vl-gym train --help)",
        description="Train a gallery policy with stable-baselines3.",
    )
    p.add_argument("--config", help=f"training config (TOML or JSON; default: {DEFAULT_CONFIG})")
    p.add_argument("--name", help="run name (default: the config's); output in runs/<name>/")
    p.add_argument("--timesteps", type=int, dest="total_timesteps", help="override total_timesteps")
    p.add_argument("--seed", type=int, help="override the seed")
    p.add_argument("--runs-dir", dest="runs_dir", help="override the runs directory (created if missing)")
    p.add_argument(
        "--resume",
        help="a checkpoint (model_*.zip) to continue from, or an interrupted run's folder to finish "
        "with its own config (DAgger from its last iteration, PPO from its latest checkpoint)",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..config import config_error
    from ..lab.train import check_checkpoint, train
    from ..lab.train_config import load_train_config

    progress = False if args.no_progress else None
    if args.resume and Path(args.resume).is_dir():
        folder = Path(args.resume)
        overrides = {"--config": args.config, "--name": args.name, "--seed": args.seed}
        overrides.update({"--timesteps": args.total_timesteps, "--runs-dir": args.runs_dir})
        given = [option for option, value in overrides.items() if value is not None]
        if given:
            raise config_error(given[0], f"a run resumed in place ({args.resume!r}) keeps its own config.json")
        if not (folder / "config.json").is_file():
            raise config_error("--resume", f"{args.resume!r} holds no config.json: not a run folder")
        cfg = load_train_config(folder / "config.json", name=folder.name, runs_dir=str(folder.parent))
        train(cfg, resume=str(folder), progress=progress)
        return 0
    cfg = load_train_config(
        args.config or DEFAULT_CONFIG,
        name=args.name,
        total_timesteps=args.total_timesteps,
        seed=args.seed,
        runs_dir=args.runs_dir,
    )
    if args.resume:  # before the run folder is made
        check_checkpoint(cfg, args.resume)
    output_dir("runs_dir", Path(cfg.runs_dir) / cfg.name)
    train(cfg, resume=args.resume, progress=progress)
    return 0
