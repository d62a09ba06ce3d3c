"""Train a policy that replaces the analytic planner (``vl-gym train``, ``training/train.py``).

    vl-gym train --config configs/train/ppo_gallery.toml [--name NAME] [--timesteps N] [--resume CKPT]

Everything of a run goes to ``runs/<name>/``: ``model.zip`` and ``vecnormalize.pkl`` (the
observation/reward normalisation, needed to run the model), ``checkpoints/``, TensorBoard
logs in ``tb/``, periodic evaluations on held-out galleries (``evaluations.npz``), the
monitor log of training episodes (``monitor.csv``), ``imitation.json`` (one record per DAgger
iteration, when ``[imitation]`` is on), ``learning_curve.png`` and ``summary.json``
(throughput and the share of wall time spent in the environment).
"""

from __future__ import annotations

import copy
import inspect
import json
import os
import time
from dataclasses import asdict, dataclass, field, fields, is_dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from ..config import read_config_file
from .curriculum import CurriculumConfig, make_callback
from .imitation import ImitationConfig, imitate

ALGOS = ("ppo", "sac")
# Seeds of evaluation galleries start here; training streams are seeded from `seed` + i,
# i < num_envs, so the two never share a seed.
HELD_OUT_SEED = 1_000_000


@dataclass
class NormalizeConfig:
    """``VecNormalize`` of observations and rewards (``gamma``: the reward's discount)."""

    obs: bool = True
    reward: bool = True
    gamma: float = 0.99


@dataclass
class EvalConfig:
    """Periodic evaluation: every ``freq_steps`` env steps, one episode on each of the
    ``n_galleries`` galleries seeded ``seed`` up (held out from training)."""

    freq_steps: int = 100_000
    n_galleries: int = 64
    seed: int = HELD_OUT_SEED


@dataclass
class TrainConfig:
    """One training run. ``env``: env config keys (see :mod:`vl_gym.config`); ``algo_kwargs``:
    passed to the SB3 algorithm; ``num_threads`` 0: one per core; output in ``runs_dir/name/``."""

    name: str = "ppo_gallery"
    algo: str = "ppo"
    seed: int = 0
    total_timesteps: int = 1_000_000
    num_envs: int = 32
    num_threads: int = 0
    device: str = "cpu"
    env: dict[str, Any] = field(default_factory=dict)
    normalize: NormalizeConfig = field(default_factory=NormalizeConfig)
    algo_kwargs: dict[str, Any] = field(default_factory=dict)
    eval: EvalConfig = field(default_factory=EvalConfig)
    imitation: ImitationConfig = field(default_factory=ImitationConfig)
    curriculum: CurriculumConfig = field(default_factory=CurriculumConfig)
    checkpoint_freq_steps: int = 250_000
    runs_dir: str = "runs"


def _names(cls) -> list[str]:
    return [f.name for f in fields(cls)]


_KINDS = {bool: "true or false", int: "an integer", float: "a number", str: "a string", dict: "a table"}


def _check_kinds(cfg, prefix: str = "") -> None:
    """``ValueError`` naming the first value of the dataclass ``cfg`` (recursively) not of its
    default's kind; an integer may stand for a float, a bool for nothing else."""
    defaults = type(cfg)()
    for name in _names(cfg):
        v, default = getattr(cfg, name), getattr(defaults, name)
        if is_dataclass(v):
            _check_kinds(v, f"{prefix}{name}.")
            continue
        if isinstance(v, bool) or isinstance(default, bool):
            ok = type(v) is type(default)
        else:
            ok = isinstance(v, (int, float) if isinstance(default, float) else type(default))
        if not ok:
            raise ValueError(f"{prefix}{name}: must be {_KINDS.get(type(default), type(default).__name__)}, got {v!r}")


def algo_class(algo: str):
    """The stable-baselines3 class of ``algo`` ("ppo" or "sac")."""
    from stable_baselines3 import PPO, SAC

    return {"ppo": PPO, "sac": SAC}[algo]


def load_model(algo: str, path: str | os.PathLike, option: str, **kwargs):
    """The saved ``algo`` model at ``path`` (``kwargs`` to SB3's ``load``); ``ValueError`` naming ``option`` if it
    cannot be loaded (not an SB3 zip, spaces that do not match, ...)."""
    try:
        return algo_class(algo).load(str(path), **kwargs)
    except (ValueError, KeyError, AssertionError) as e:
        raise ValueError(f"{option}: cannot load {str(path)!r} as a {algo.upper()} model: {e}") from None


def _check_kwargs(key: str, kwargs: dict[str, Any], fn, set_by_run: dict[str, str]) -> None:
    """``ValueError`` naming the first of ``kwargs`` that ``fn`` does not take, that the run sets
    itself (``set_by_run``: name to what it is set to) or that is a string for a number."""
    params = inspect.signature(fn).parameters
    valid = sorted(p for p in params if p not in set_by_run and not p.startswith("_"))
    for k, v in kwargs.items():
        if k in set_by_run:
            raise ValueError(f"{key}.{k}: set by the training run ({set_by_run[k]}), not here")
        if k not in valid:
            raise ValueError(f"{key}.{k}: not an argument of {fn.__name__}; expected one of {valid}")
        default = params[k].default
        if isinstance(v, str) and isinstance(default, (int, float)) and not isinstance(default, bool):
            raise ValueError(f"{key}.{k}: must be a number, got {v!r}")


def _check_algo_kwargs(algo: str, kwargs: dict[str, Any]) -> None:
    """``algo_kwargs`` (and its ``policy_kwargs``) against the signatures of the SB3 algorithm
    (and of its MlpPolicy), before any training; only imports SB3 if there are any."""
    if not kwargs:
        return
    cls = algo_class(algo)
    _check_kwargs(
        "algo_kwargs",
        kwargs,
        cls,
        {
            "policy": "'MlpPolicy'",
            "env": "the gallery envs",
            "seed": "the top-level seed",
            "device": "the top-level device",
            "verbose": "0",
            "tensorboard_log": "<run>/tb",
        },
    )
    policy_kwargs = kwargs.get("policy_kwargs") or {}
    if not isinstance(policy_kwargs, dict):
        raise ValueError(f"algo_kwargs.policy_kwargs: must be a table, got {policy_kwargs!r}")
    spaces = {"observation_space": "the env's", "action_space": "the env's", "lr_schedule": "from learning_rate"}
    _check_kwargs("algo_kwargs.policy_kwargs", policy_kwargs, cls.policy_aliases["MlpPolicy"], spaces)


def check_device(device: str, here: bool = False) -> None:
    """``ValueError`` naming ``device`` unless it is "auto" (SB3: CUDA if there is one) or a CPU,
    CUDA or MPS torch device; with ``here``, also unless this machine has it."""
    if device in ("cpu", "auto"):
        return  # (without importing torch)
    import torch as th

    try:
        dev = th.device(device)
    except RuntimeError:
        dev = None
    if dev is None or dev.type not in ("cpu", "cuda", "mps"):
        raise ValueError(f"device: must be 'cpu', 'cuda', 'cuda:N', 'mps' or 'auto', got {device!r}")
    count = {"cpu": 1, "cuda": th.cuda.device_count(), "mps": int(th.backends.mps.is_available())}[dev.type]
    if here and (dev.index or 0) >= count:  # SB3 would fall back to the CPU, silently
        raise ValueError(f"device: {device!r} is not available on this machine; use 'cpu' or 'auto'")


def _gallery(cfg: TrainConfig) -> dict[str, Any]:
    """The run's gallery config, as the env resolves it."""
    from ..config import build_env_config

    return build_env_config(None, **cfg.env)["gallery"]


def load_train_config(path: str | os.PathLike | None, **overrides: Any) -> TrainConfig:
    """A training config: defaults, then the TOML/JSON file, then ``overrides`` (``None`` ones
    ignored); ``normalize`` and ``eval`` tables merge over what is there, other keys replace it.
    ``ValueError`` naming the key if one is unknown or a value is out of range."""
    cfg = TrainConfig()
    for source in (read_config_file(path) if path is not None else {}, overrides):
        for k, v in source.items():
            if v is None:
                continue
            if k not in _names(TrainConfig):
                raise ValueError(f"{k}: unknown training key; expected one of {sorted(_names(TrainConfig))}")
            current = getattr(cfg, k)
            if (is_dataclass(current) or isinstance(current, dict)) and not isinstance(v, (dict, type(current))):
                raise ValueError(f"{k}: must be a table, got {v!r}")
            if is_dataclass(current) and not isinstance(v, type(current)):
                unknown = set(v) - set(_names(current))
                if unknown:
                    raise ValueError(f"{k}: unknown keys {sorted(unknown)}")
                v = replace(current, **v)
            setattr(cfg, k, v)
    if cfg.algo not in ALGOS:
        raise ValueError(f"algo: must be one of {ALGOS}, got {cfg.algo!r}")
    cfg.imitation.validate()
    cfg.curriculum.validate(_gallery(cfg))
    if cfg.imitation.iterations and cfg.algo != "ppo":
        raise ValueError(f"imitation: needs algo = 'ppo' (a Gaussian policy to fit), got {cfg.algo!r}")
    if not isinstance(cfg.num_envs, int) or cfg.num_envs < 1:
        raise ValueError(f"num_envs: must be a positive integer, got {cfg.num_envs!r}")
    # With imitation, RL may be skipped (0 steps); without, it is the whole run.
    least = 0 if cfg.imitation.iterations else 1
    if not isinstance(cfg.total_timesteps, int) or cfg.total_timesteps < least:
        raise ValueError(f"total_timesteps: must be an integer >= {least}, got {cfg.total_timesteps!r}")
    for key, v in (("eval.n_galleries", cfg.eval.n_galleries), ("eval.freq_steps", cfg.eval.freq_steps)):
        if not isinstance(v, int) or v < 1:
            raise ValueError(f"{key}: must be a positive integer, got {v!r}")
    if not isinstance(cfg.checkpoint_freq_steps, int) or cfg.checkpoint_freq_steps < 1:
        raise ValueError(f"checkpoint_freq_steps: must be a positive integer, got {cfg.checkpoint_freq_steps!r}")
    _check_kinds(cfg)  # every other value (the checks above name their ranges too)
    if not 0 <= cfg.seed < 2**32:  # numpy's, so SB3's
        raise ValueError(f"seed: must be in [0, 2**32 - 1], got {cfg.seed}")
    check_device(cfg.device)  # whether this machine has it: in train, which runs where the training does
    _check_algo_kwargs(cfg.algo, cfg.algo_kwargs)
    if cfg.eval.seed < cfg.seed + cfg.num_envs:
        raise ValueError("eval.seed: must exceed seed + num_envs so evaluation galleries are held out")
    return cfg


def _timed(venv):
    """Wrap ``venv`` to time its step calls (for the environment's share of wall time)."""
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
    timer = _timed(train)
    monitor = VecMonitor(
        timer,
        filename=str(run_dir / Monitor.EXT) if run_dir else None,
        info_keywords=("is_success", "collisions", "coverage"),
    )
    train_env = VecNormalize(monitor, norm_obs=norm.obs, norm_reward=norm.reward, gamma=norm.gamma)
    ev = cfg.eval
    eval_core = make_vec_env(ev.n_galleries, num_threads=cfg.num_threads, fixed_seed=ev.seed, **cfg.env)
    # Wrapped like the training env: SB3 syncs normalisation stats wrapper by wrapper.
    eval_env = VecNormalize(VecMonitor(_timed(eval_core)), norm_obs=norm.obs, norm_reward=False, training=False)
    return train_env, eval_env, timer


def build_model(cfg: TrainConfig, env, run_dir: Path | None):
    cls = algo_class(cfg.algo)
    kwargs = copy.deepcopy(cfg.algo_kwargs)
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
        raise ValueError(f"algo_kwargs: {cls.__name__} refuses them: {e}") from None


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


def plot_learning_curve(run_dir: Path) -> Path | None:
    """``learning_curve.png``: training episode return and evaluation success against steps."""
    from stable_baselines3.common.monitor import get_monitor_files, load_results

    from .plots import _plt

    if not get_monitor_files(str(run_dir)):  # written by make_envs' VecMonitor
        return None
    episodes = load_results(str(run_dir))
    plt = _plt()
    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 3.8))
    if len(episodes):
        r = episodes["r"].to_numpy()
        steps = np.cumsum(episodes["l"].to_numpy())  # episode lengths summed: env steps
        num_envs = json.loads((run_dir / "config.json").read_text())["num_envs"]
        k = max(1, len(r) // 100)
        smooth = np.convolve(r, np.ones(k) / k, mode="valid")
        a.plot(steps[k - 1 :], smooth)
        a.set_title(f"training episode return ({num_envs} envs, moving mean of {k})")
    a.set_xlabel("env steps")
    a.set_ylabel("return")
    imitation = run_dir / "imitation.json"
    if imitation.exists():  # DAgger's steps come first; RL's count on from them
        hist = json.loads(imitation.read_text())
        x = [h["samples"] for h in hist]
        b.plot(x, [h["success"] for h in hist], marker="s", color="tab:orange", label="imitation rollouts")
        b.plot(x[-1], hist[-1]["eval_success"], marker="*", ms=12, color="tab:green", ls="", label="after imitation")
    evals = run_dir / "evaluations.npz"
    if evals.exists():
        d = np.load(evals)
        if "successes" in d and len(d["successes"]):
            b.plot(d["timesteps"], d["successes"].mean(axis=1), marker="o", color="tab:green", label="RL, held out")
            ret = b.twinx()
            ret.plot(d["timesteps"], d["results"].mean(axis=1), marker=".", color="tab:blue")
            ret.set_ylabel("mean return (deterministic)", color="tab:blue")
    if b.lines:
        b.legend(fontsize=8, loc="lower right")
    b.set_ylim(-0.02, 1.02)
    for ax in (a, b):
        ax.ticklabel_format(axis="x", style="sci", scilimits=(0, 0))
    b.set_xlabel("env steps")
    b.set_ylabel("success rate", color="tab:green")
    b.set_title("success: imitation rollouts, then held-out galleries")
    fig.tight_layout()
    path = run_dir / "learning_curve.png"
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def train(cfg: TrainConfig, resume: str | None = None, progress: bool = True) -> Path:
    """Run one training as configured; return the run directory."""
    from stable_baselines3.common.callbacks import CheckpointCallback, EvalCallback
    from stable_baselines3.common.vec_env import VecNormalize

    check_device(cfg.device, here=True)
    if resume and not Path(resume).is_file():
        raise ValueError(f"--resume: no such file {resume!r}")
    run_dir = Path(cfg.runs_dir) / cfg.name
    run_dir.mkdir(parents=True, exist_ok=True)
    (run_dir / "config.json").write_text(json.dumps(asdict(cfg), indent=2))
    train_env, eval_env, timer = make_envs(cfg, run_dir)
    if resume:
        ckpt = Path(resume)
        # CheckpointCallback writes model_<n>_steps.zip beside model_vecnormalize_<n>_steps.pkl.
        norm = ckpt.with_name(ckpt.name.replace("model_", "model_vecnormalize_", 1).replace(".zip", ".pkl"))
        if ckpt.name == "model.zip":
            norm = ckpt.with_name("vecnormalize.pkl")
        if norm.exists():
            train_env = VecNormalize.load(str(norm), train_env.venv)
        model = load_model(cfg.algo, ckpt, "--resume", env=train_env, device=cfg.device)
    else:
        model = build_model(cfg, train_env, run_dir)
    start = time.perf_counter()
    if cfg.imitation.iterations and not resume:
        history = imitate(model, train_env, cfg.imitation, cfg.seed, run_dir)
        eval_env.obs_rms = train_env.obs_rms
        history[-1]["eval_success"] = success_rate(model, eval_env)
        print(f"imitation: held-out success {history[-1]['eval_success']:.3f} on {eval_env.num_envs} galleries")
        (run_dir / "imitation.json").write_text(json.dumps(history, indent=2))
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
        callbacks.append(make_callback(cfg.curriculum, _gallery(cfg)))
    if cfg.total_timesteps:
        model.learn(
            total_timesteps=cfg.total_timesteps,
            callback=callbacks,
            progress_bar=progress,
            reset_num_timesteps=not resume,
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
    print(
        f"trained {summary['total_timesteps']} steps in {wall:.0f} s ({summary['env_steps_per_s']:.0f} env steps/s, "
        f"{100 * summary['env_share_of_wall_time']:.1f}% of wall time in the env) -> {run_dir}"
    )
    return run_dir
