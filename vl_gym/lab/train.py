"""Train a policy that replaces the analytic planner (``vl-gym train``, ``training/train.py``).

    vl-gym train --config configs/train/dagger_gallery.toml [--name NAME] [--timesteps N] [--resume CKPT]
    vl-gym train --resume runs/<name>      # finish an interrupted run, with its own config

Everything of a run goes to ``runs/<name>/``: ``model.zip`` and ``vecnormalize.pkl`` (the
observation/reward normalisation, needed to run the model), ``checkpoints/``, TensorBoard
logs in ``tb/`` (PPO's, and DAgger's per iteration in ``tb/dagger``),
``imitation_checkpoint.pt`` (DAgger's state after its last iteration, see :mod:`.checkpoint`),
periodic evaluations on held-out galleries (``evaluations.npz``), the monitor log of training
episodes (``monitor.csv``), ``imitation.json`` (one record per DAgger iteration, when
``[imitation]`` is on), ``learning_curve.png``, ``summary.json`` (throughput and the share of
wall time spent in the environment) and ``streams.json`` (the seeds of the training and
evaluation envs and how they were derived).
"""

from __future__ import annotations

import copy
import json
import os
import time
from dataclasses import asdict
from pathlib import Path

import numpy as np

from ..config import build_env_config, config_error
from ..envs import env_spec, spec_spaces
from .checkpoint import iteration_seeds
from .curriculum import make_callback
from .hard_levels import replay_callback
from .imitation import imitate
from .plots import plot_learning_curve
from .train_config import TrainConfig, activation, algo_class, check_device, run_gallery
from .train_envs import make_envs, streams


def load_model(algo: str, path: str | os.PathLike, option: str, **kwargs):
    """The saved ``algo`` model at ``path`` (``kwargs`` to SB3's ``load``); ``ConfigError`` naming ``option`` if it
    cannot be loaded (not an SB3 zip, spaces that do not match, ...)."""
    try:
        return algo_class(algo).load(str(path), **kwargs)
    except (ValueError, KeyError, AssertionError) as e:
        raise config_error(option, f"cannot load {str(path)!r} as a {algo.upper()} model: {e}") from None


def check_checkpoint(cfg: TrainConfig, path: str) -> None:
    """``ConfigError`` naming ``--resume`` unless ``path`` is a ``cfg.algo`` model whose spaces are
    the run's env's: checked before the run writes anything."""
    if not Path(path).is_file():
        raise config_error("--resume", f"no such file {path!r}")
    model = load_model(cfg.algo, path, "--resume", device=cfg.device)
    obs, act = spec_spaces(env_spec(build_env_config(None, **cfg.env)))
    got = (model.observation_space.shape, model.action_space.shape)
    if got != (obs.shape, act.shape):
        raise config_error(
            "--resume",
            f"{path!r} observes {got[0]} and acts {got[1]}, "
            f"but this run's env observes {obs.shape} and acts {act.shape}",
        )


def policy_kwargs(cfg: TrainConfig) -> dict:
    """``cfg``'s ``policy_kwargs`` for SB3: the activation and features extractor named by string
    as their classes, the station extractor's arguments from the run's env."""
    kwargs = copy.deepcopy(cfg.algo_kwargs.get("policy_kwargs") or {})
    if "activation_fn" in kwargs:
        kwargs["activation_fn"] = activation(kwargs["activation_fn"])
    if "features_extractor_class" in kwargs:
        from .networks import FEATURES, station_kwargs

        spec = env_spec(build_env_config(None, **cfg.env))
        kwargs["features_extractor_kwargs"] = station_kwargs(spec, **kwargs.get("features_extractor_kwargs", {}))
        kwargs["features_extractor_class"] = FEATURES[kwargs["features_extractor_class"]]
    return kwargs


def build_model(cfg: TrainConfig, env, run_dir: Path | None):
    """The run's SB3 model on ``env`` (``MlpPolicy``, its seed, device and ``algo_kwargs``; TensorBoard logs in
    ``run_dir/tb``); ``ConfigError`` naming ``algo_kwargs`` if SB3 refuses them."""
    cls = algo_class(cfg.algo)
    kwargs = {**copy.deepcopy(cfg.algo_kwargs), "policy_kwargs": policy_kwargs(cfg)}
    try:
        return cls(
            "MlpPolicy",
            env,
            seed=cfg.seed,
            device=cfg.device,
            verbose=0,
            tensorboard_log=str(run_dir / "tb") if run_dir else None,
            **kwargs,
        )
    except (TypeError, ValueError, AssertionError) as e:  # SB3 checks its arguments with asserts
        raise config_error("algo_kwargs", f"{cls.__name__} refuses them: {e}") from None


def success_rate(model, env) -> float:
    """Deterministic success over the first episode of each of ``env``'s envs."""
    obs = env.reset()
    done = np.zeros(env.num_envs, bool)
    success = np.zeros(env.num_envs)
    while not done.all():
        act, _ = model.predict(obs, deterministic=True)
        obs, _, dones, infos = env.step(act)
        for i in np.flatnonzero(dones & ~done):
            success[i] = float(infos[i].get("is_success", False))
        done |= dones
    return float(success.mean())


def latest_checkpoint(run_dir: Path) -> Path | None:
    """The PPO/SAC checkpoint of ``run_dir`` with the most steps (``checkpoints/model_<n>_steps.zip``), or None."""
    found = []
    for f in (Path(run_dir) / "checkpoints").glob("model_*_steps.zip"):
        steps = f.name[len("model_") : -len("_steps.zip")]
        if steps.isdigit():
            found.append((int(steps), f))
    return max(found)[1] if found else None


def _normaliser_of(ckpt: Path) -> Path:
    """The VecNormalize statistics saved beside the model ``ckpt``."""
    if ckpt.name == "model.zip":
        return ckpt.with_name("vecnormalize.pkl")
    # CheckpointCallback writes model_<n>_steps.zip beside model_vecnormalize_<n>_steps.pkl.
    return ckpt.with_name(ckpt.name.replace("model_", "model_vecnormalize_", 1).replace(".zip", ".pkl"))


def _keep_monitor_log(run_dir: Path) -> None:
    """Before a resumed run's monitor starts its log afresh: the old one renamed, where the
    learning curve (SB3's ``load_results``, every ``*monitor.csv``) still reads it."""
    log = run_dir / "monitor.csv"
    if log.exists():
        k = 1
        while (run_dir / f"before_resume_{k}.monitor.csv").exists():
            k += 1
        os.replace(log, run_dir / f"before_resume_{k}.monitor.csv")


def train(cfg: TrainConfig, resume: str | None = None, progress: bool | None = None) -> Path:
    """Run one training as configured; return the run directory.

    ``resume`` is a checkpoint (``model_*.zip``) to go on from for another ``total_timesteps``,
    or a run folder (this config's) to finish: an interrupted DAgger goes on from its last
    iteration (:mod:`.checkpoint`) and ends exactly as the uninterrupted run; an interrupted
    PPO run goes on from its latest checkpoint up to ``total_timesteps`` (its rollouts restart
    from fresh episodes, so it is not bit-identical). ``progress``: see :mod:`.progress`."""
    from stable_baselines3.common.callbacks import CheckpointCallback, EvalCallback
    from stable_baselines3.common.vec_env import VecNormalize

    from .progress import enabled

    check_device(cfg.device, here=True)
    run_dir = Path(cfg.runs_dir) / cfg.name
    in_place = resume is not None and Path(resume).is_dir()
    if in_place and Path(resume).resolve() != run_dir.resolve():
        raise config_error("--resume", f"{resume!r} is not this run's folder {str(run_dir)!r}")
    ckpt = latest_checkpoint(run_dir) if in_place else Path(resume) if resume else None
    if ckpt is not None:
        check_checkpoint(cfg, str(ckpt))
    run_dir.mkdir(parents=True, exist_ok=True)
    (run_dir / "config.json").write_text(json.dumps(asdict(cfg), indent=2))
    (run_dir / "streams.json").write_text(json.dumps(streams(cfg), indent=2))
    if in_place:
        _keep_monitor_log(run_dir)
    train_env, eval_env, timer = make_envs(cfg, run_dir)
    if ckpt is not None:
        norm = _normaliser_of(ckpt)
        if norm.exists():
            train_env = VecNormalize.load(str(norm), train_env.venv)
        model = load_model(cfg.algo, ckpt, "--resume", env=train_env, device=cfg.device)
    else:
        model = build_model(cfg, train_env, run_dir)
    start = time.perf_counter()
    if cfg.imitation.iterations and ckpt is None:

        def held_out() -> float:
            eval_env.obs_rms = train_env.obs_rms
            return success_rate(model, eval_env)

        history = imitate(
            model, train_env, cfg.imitation, cfg.seed, run_dir, evaluate=held_out, resume=in_place, progress=progress
        )
        print(f"imitation: held-out success {history[-1]['eval_success']:.3f} on {eval_env.num_envs} galleries")
        (run_dir / "imitation.json").write_text(json.dumps(history, indent=2))
        # RL starts from envs reset from seeds of (seed, iterations), as a resumed DAgger's does.
        train_env.unwrapped.seed(iteration_seeds(cfg.seed, cfg.imitation.iterations, cfg.num_envs))
    per_env = lambda steps: max(1, steps // cfg.num_envs)  # noqa: E731 - callbacks count calls
    callbacks = [
        EvalCallback(
            eval_env,
            n_eval_episodes=cfg.eval.n_galleries,
            eval_freq=per_env(cfg.eval.freq_steps),
            log_path=str(run_dir),
            best_model_save_path=None,
            deterministic=True,
            verbose=0,
        ),
        CheckpointCallback(
            per_env(cfg.checkpoint_freq_steps),
            str(run_dir / "checkpoints"),
            name_prefix="model",
            save_vecnormalize=True,
        ),
    ]
    if cfg.curriculum.enabled:
        callbacks.append(make_callback(cfg.curriculum, run_gallery(cfg)))
    c = cfg.curriculum
    if c.hard_share:
        callbacks.append(replay_callback(c.hard_share, c.hard_every_steps, c.hard_candidates, c.hard_size, cfg.seed))
    # Resuming a run in place finishes its budget; resuming from a checkpoint adds one.
    steps = cfg.total_timesteps - model.num_timesteps if in_place and ckpt is not None else cfg.total_timesteps
    if steps > 0:
        model.learn(
            total_timesteps=steps,
            callback=callbacks,
            progress_bar=enabled(progress),
            reset_num_timesteps=ckpt is None,
            tb_log_name=cfg.algo,
        )
    wall = time.perf_counter() - start
    model.save(run_dir / "model.zip")
    train_env.save(str(run_dir / "vecnormalize.pkl"))
    summary = {
        "total_timesteps": int(model.num_timesteps),
        "wall_s": wall,
        "env_steps_per_s": timer.steps / wall,
        "env_share_of_wall_time": timer.seconds / wall,
        "env_only_steps_per_s": timer.steps / max(timer.seconds, 1e-9),
    }
    evals = run_dir / "evaluations.npz"
    if evals.exists():
        d = np.load(evals)
        if "successes" in d and len(d["successes"]):
            summary["last_eval_success"] = float(d["successes"][-1].mean())
    (run_dir / "summary.json").write_text(json.dumps(summary, indent=2))
    plot_learning_curve(run_dir)
    how = f"{timer.steps:,} env steps ({summary['total_timesteps']:,} of them {cfg.algo.upper()}'s)"
    print(
        f"trained on {how} in {wall:.0f} s ({summary['env_steps_per_s']:.0f} env steps/s, "
        f"{100 * summary['env_share_of_wall_time']:.1f}% of wall time in the env) -> {run_dir}"
    )
    return run_dir
