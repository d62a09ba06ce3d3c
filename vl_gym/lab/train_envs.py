"""A training run's envs: the native SB3 batch, monitored and normalised, its held-out
evaluation batch wrapped alike, and the timer of their step calls (the environment's share of
wall time).

Env i of the training batch is seeded ``stream_seeds(seed, num_envs, "train")[i]`` and
evaluation gallery i ``stream_seeds(eval.seed, eval.n_galleries, "eval")[i]`` (see
:mod:`.seeds`): independent streams for every run seed, never the evaluation's."""

from __future__ import annotations

import time
from pathlib import Path

from .seeds import describe, stream_seeds
from .train_config import TrainConfig


def timed(venv):
    """``venv`` wrapped in a ``StepTimer``: ``seconds`` spent in its step calls and the env
    ``steps`` they took (for the environment's share of wall time)."""
    from stable_baselines3.common.vec_env import VecEnvWrapper

    class StepTimer(VecEnvWrapper):
        def __init__(self, v):
            super().__init__(v)
            self.seconds = 0.0
            self.steps = 0

        def reset(self):
            return self.venv.reset()

        def step_async(self, actions):
            self._t0 = time.perf_counter()
            self.venv.step_async(actions)

        def step_wait(self):
            out = self.venv.step_wait()
            self.seconds += time.perf_counter() - self._t0
            self.steps += self.num_envs
            return out

    return StepTimer(venv)


def seeded_streams(venv, purpose: str):
    """``venv`` (a ``GallerySB3VecEnv``) wrapped so that ``seed(s)`` seeds env i with
    ``stream_seeds(s, num_envs, purpose)[i]`` rather than SB3's ``s + i``. SB3 seeds the env
    with the run's seed whenever it builds or loads a model, so the derivation sits here."""
    from stable_baselines3.common.vec_env import VecEnvWrapper

    class StreamSeeds(VecEnvWrapper):
        def reset(self):
            return self.venv.reset()

        def step_wait(self):
            return self.venv.step_wait()

        def seed(self, seed=None):
            return self.venv.seed(None if seed is None else stream_seeds(seed, self.num_envs, purpose))

    return StreamSeeds(venv)


def streams(cfg: TrainConfig) -> dict:
    """The seeds of the run's training and periodic evaluation envs, and a ``note``: the sentence
    that says how they were derived (the run's ``streams.json``)."""
    ev = cfg.eval
    note = (
        f"training galleries: {describe(cfg.seed, cfg.num_envs, 'train')}; periodic evaluation galleries: "
        f"{describe(ev.seed, ev.n_galleries, 'eval')}; `vl-gym evaluate`'s galleries: seeds below 2^62; all disjoint."
    )
    return {
        "note": note,
        "train": stream_seeds(cfg.seed, cfg.num_envs, "train"),
        "eval": stream_seeds(ev.seed, ev.n_galleries, "eval"),
    }


def make_envs(cfg: TrainConfig, run_dir: Path | None):
    """(training env, evaluation env, step timer) as configured; both are VecNormalize'd."""
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

    from ..sb3 import GallerySB3VecEnv

    norm = cfg.normalize
    train = seeded_streams(GallerySB3VecEnv(cfg.num_envs, num_threads=cfg.num_threads, **cfg.env), "train")
    train.seed(cfg.seed)
    timer = timed(train)
    monitor = VecMonitor(
        timer,
        filename=str(run_dir / Monitor.EXT) if run_dir else None,
        info_keywords=("is_success", "collisions", "coverage"),
    )
    train_env = VecNormalize(monitor, norm_obs=norm.obs, norm_reward=norm.reward, gamma=norm.gamma)
    ev = cfg.eval
    held_out = stream_seeds(ev.seed, ev.n_galleries, "eval")
    eval_core = GallerySB3VecEnv(ev.n_galleries, num_threads=cfg.num_threads, fixed_seed=held_out, **cfg.env)
    # Wrapped like the training env: SB3 syncs normalisation stats wrapper by wrapper (fixed_seed
    # reseeds it at every reset, whatever seed() was given).
    eval_core = seeded_streams(eval_core, "eval")
    eval_env = VecNormalize(VecMonitor(timed(eval_core)), norm_obs=norm.obs, norm_reward=False, training=False)
    return train_env, eval_env, timer
