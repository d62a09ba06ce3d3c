"""A training run's envs: the native SB3 batch, monitored and normalised, its held-out
evaluation batch wrapped alike, and the timer of their step calls (the environment's share of
wall time)."""

from __future__ import annotations

import time
from pathlib import Path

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


def make_envs(cfg: TrainConfig, run_dir: Path | None):
    """(training env, evaluation env, step timer) as configured; both are VecNormalize'd."""
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

    from ..sb3 import make_vec_env

    norm = cfg.normalize
    train = make_vec_env(cfg.num_envs, num_threads=cfg.num_threads, seed=cfg.seed, **cfg.env)
    timer = timed(train)
    monitor = VecMonitor(
        timer,
        filename=str(run_dir / Monitor.EXT) if run_dir else None,
        info_keywords=("is_success", "collisions", "coverage"),
    )
    train_env = VecNormalize(monitor, norm_obs=norm.obs, norm_reward=norm.reward, gamma=norm.gamma)
    ev = cfg.eval
    eval_core = make_vec_env(ev.n_galleries, num_threads=cfg.num_threads, fixed_seed=ev.seed, **cfg.env)
    # Wrapped like the training env: SB3 syncs normalisation stats wrapper by wrapper.
    eval_env = VecNormalize(VecMonitor(timed(eval_core)), norm_obs=norm.obs, norm_reward=False, training=False)
    return train_env, eval_env, timer
