"""Imitation (DAgger): a policy that reads only the observation, taught by a planner that sees
the whole gallery: the CentreLinePlanner heuristic (``teacher = "centreline"``, the default),
the search-based OraclePlanner (``"oracle"``), or the two as one (``"rule_then_search"``): the
oracle flying CentreLinePlanner's rule on every course the rule passes nominally and its
searched path on the others, so the student sees the rule's actions wherever they pass and a
path where they do not (over three seeds its students do no better so far: benches/README.md).
Taught by the oracle alone, the default run's
student is far worse so far than taught by the heuristic (seed 0: 0.65 on held-out random
galleries, where the heuristic's students score about 0.99; 0 on the paper's gallery), and its
fit stalls (loss 0.6 of the labels' spread): the oracle's plan is global (its heading and
offset and where it stops to fold depend on the whole course), which the student does not
recover from its observation.

With ``mutant_share`` > 0, that share of the episodes flies mutants of the generator's galleries
(:class:`Mutants`), so the student also sees the states of galleries the generator does not
draw, as the adversarial evaluation's are; with ``replay_failures`` > 0, that share of those
episodes flies instead a gallery on which an earlier episode of the run failed, as it was
(prioritised replay of the student's own failures, PLR style). With ``hard_share`` > 0, that
share of the episodes flies the certified levels the student did worst on after the last fit
(:mod:`vl_gym.lab.hard_levels`), taught there by the search oracle.

Each iteration rolls out a mixture — the expert's action with probability ``beta``, else the
student's (plus Gaussian exploration noise) — on random galleries of the training generator,
labels every visited observation with the expert's action, adds them to the dataset, and fits
the student's mean action to the labels over the whole dataset (squared error, each action
entry in units of its labels' spread). ``beta`` starts at 1 (the expert drives) and decays
geometrically, so later iterations collect the states the student itself reaches (Ross et al.,
2011).

The oracle searches each course before it flies it (one to several seconds of CPU), so with
``galleries_per_iteration`` > 0 each iteration draws that many fresh galleries of the env's
generator (a ``pool``, seeded from the run's ``"imitation"`` streams) and flies each several
times, under fresh disturbances; the oracle searches each once. 0 (the default) flies a fresh
gallery every episode.

The student is the SB3 policy of the run (``model.policy``), trained on the observations as
the run's ``VecNormalize`` normalises them, so the result loads, evaluates and fine-tunes like
any other run.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from ..config import MAX_POOL, config_error
from .checkpoint import FILE, global_rng_states, iteration_seeds, load_state, save_state, set_global_rng_states
from .hard_levels import HardLevels, Student, start_on
from .mutants import walls_gallery
from .seeds import stream_seeds

TEACHERS = ("oracle", "centreline", "rule_then_search")


@dataclass
class ImitationConfig:
    """DAgger before (or instead of) RL; ``iterations`` 0 switches it off.

    ``steps_per_iteration`` env steps are collected per iteration (over all envs); the student
    is then fitted with ``epochs`` times as many samples as were collected, in minibatches of
    ``batch_size`` drawn from the whole aggregated dataset, at ``learning_rate`` (so each
    iteration costs the same); ``beta_decay`` multiplies the expert's share each iteration;
    ``noise_std`` is added to the student's actions while collecting (action units, [-1, 1]);
    ``teacher`` is the expert (one of ``TEACHERS``), ``margin_m`` its clearance margin and
    ``lead_m`` how far before the station that needs it its rule finishes a fold;
    ``centring_weight`` the oracle's (what keeping off the centre line costs; 0: none);
    ``galleries_per_iteration`` the fresh galleries each iteration flies (0: a fresh one every
    episode); ``mutant_share`` the share of episodes flown on mutants of the generator's
    galleries (see ``Mutants``), and ``replay_failures`` the share of those that fly a gallery an
    earlier episode failed on instead; ``hard_share`` the share of episodes flown on the
    certified levels the student failed or passed most narrowly after the last fit (see
    :class:`~vl_gym.lab.hard_levels.HardLevels`: ``hard_candidates`` fresh ones tried each
    iteration, ``hard_size`` kept), where the oracle teaches; ``log_std`` the policy's log standard
    deviation afterwards (the exploration RL fine-tuning starts from); ``save_dataset`` writes
    the aggregated observations (raw) and labels to ``imitation_data.npz`` in the run."""

    iterations: int = 0
    steps_per_iteration: int = 40_000
    epochs: int = 4
    batch_size: int = 512
    learning_rate: float = 1e-3
    beta_decay: float = 0.5
    noise_std: float = 0.1
    teacher: str = "centreline"
    margin_m: float = 0.025
    lead_m: float = 0.0
    centring_weight: float = 0.0
    galleries_per_iteration: int = 0
    mutant_share: float = 0.0
    replay_failures: float = 0.0
    hard_share: float = 0.0
    hard_candidates: int = 48
    hard_size: int = 32
    log_std: float = -1.6
    save_dataset: bool = False

    def validate(self) -> None:
        """A ``ConfigError`` naming ``imitation.<key>`` if a value is of the wrong kind or out of range."""
        for key in (
            "iterations",
            "steps_per_iteration",
            "epochs",
            "batch_size",
            "galleries_per_iteration",
            "hard_candidates",
            "hard_size",
        ):
            v, least = getattr(self, key), 0 if key in ("iterations", "galleries_per_iteration") else 1
            if isinstance(v, bool) or not isinstance(v, int) or v < least:
                raise config_error(f"imitation.{key}", f"must be an integer >= {least}, got {v!r}")
        if self.galleries_per_iteration > MAX_POOL:
            raise config_error("imitation.galleries_per_iteration", f"must be at most {MAX_POOL}")
        if self.teacher not in TEACHERS:
            raise config_error("imitation.teacher", f"must be one of {TEACHERS}, got {self.teacher!r}")
        ranges = {"learning_rate": (1e-6, 1.0), "beta_decay": (0, 1), "noise_std": (0, 2), "margin_m": (0, 0.5)}
        ranges["lead_m"] = (0, 2)
        ranges["centring_weight"], ranges["mutant_share"], ranges["replay_failures"] = (0, 100), (0, 1), (0, 1)
        ranges["hard_share"] = (0, 1)
        for key, (lo, hi) in ranges.items():
            v = getattr(self, key)
            if not isinstance(v, (int, float)) or not lo <= v <= hi:
                raise config_error(f"imitation.{key}", f"must be in [{lo}, {hi}], got {v!r}")
        if self.replay_failures and not self.mutant_share:
            raise config_error("imitation.replay_failures", "replays in the episodes mutant_share replaces: set it > 0")
        if self.hard_share + self.mutant_share > 1:
            raise config_error(
                "imitation.hard_share",
                f"with mutant_share, at most 1 of the episodes: {self.hard_share} + {self.mutant_share} > 1",
            )


def _loss(policy, x, y, scale):
    """Mean squared error of the policy's mean action, each action entry in units of its
    labels' spread (so small but critical entries, e.g. the lateral speed in a neck, count)."""
    return (((policy.get_distribution(x).distribution.mean - y) * scale) ** 2).mean()


def _fit(policy, opt, obs: np.ndarray, target: np.ndarray, updates: int, batch: int, rng) -> tuple[float, float]:
    """``updates`` Adam steps on minibatches drawn from the whole dataset; the loss before and
    after (on a sample of the dataset)."""
    import torch as th

    x, y = th.as_tensor(obs, dtype=th.float32), th.as_tensor(target, dtype=th.float32)
    scale = 1.0 / th.clamp(y.std(dim=0), min=0.05)
    probe = th.as_tensor(rng.choice(len(x), size=min(len(x), 8192), replace=False))
    with th.no_grad():
        before = _loss(policy, x[probe], y[probe], scale).item()
    for _ in range(updates):
        idx = th.as_tensor(rng.integers(0, len(x), size=batch))
        loss = _loss(policy, x[idx], y[idx], scale)
        opt.zero_grad()
        loss.backward()
        opt.step()
    with th.no_grad():
        after = _loss(policy, x[probe], y[probe], scale).item()
    return before, after


class Mutants:
    """Episodes on mutants of the training generator's galleries (PLR / ACCEL style): when an
    env's episode ends, with probability ``share`` its next one flies a mutant (one to three
    moves of :mod:`vl_gym.lab.mutants`) of one of ``n_parents`` galleries of the generator,
    drawn from the run's ``"imitation"`` streams, which no evaluation draws from. Mutants are
    not certified: the teacher labels what it flies, passable or not. One whose walls cross
    is drawn again. With ``replay`` > 0, that share of those episodes flies instead one of the
    last ``REPLAYED`` galleries on which an episode failed, as it was (once there are any; a
    replay that fails again is not added twice, so galleries nobody passes do not crowd out
    the rest). The env's galleries must be ``random`` or a ``pool`` of them."""

    REPLAYED = 64

    def __init__(self, env, share: float, seed: int, n_parents: int = 48, replay: float = 0.0):
        from collections import deque

        from . import adversarial

        gallery = env.unwrapped.config["gallery"]
        generator = gallery.get("random", {}) if gallery.get("kind") == "pool" else gallery
        cfg = {k: v for k, v in env.unwrapped.config.items() if k not in ("gallery", "randomize")}
        self.parents = adversarial.parents(cfg, [], n_parents, seed, "imitation", generator)
        self.env, self.share, self.flown, self.invalid = env, share, 0, 0
        self.rng = np.random.default_rng(stream_seeds(seed, 1, "imitation")[0])
        self.replay, self.replayed, self.failures = replay, 0, deque(maxlen=self.REPLAYED)
        # The gallery each env flies (None: a replay), kept only to replay it if it fails.
        self.flying = [walls_gallery(env.unwrapped.course(i)) for i in range(env.num_envs)] if replay else []

    def restart(self) -> None:
        """After a reset of every env: the galleries they fly now are the ones to replay if they fail."""
        if self.replay:
            self.flying = [walls_gallery(self.env.unwrapped.course(i)) for i in range(self.env.num_envs)]

    def state(self) -> dict:
        """What :meth:`load` restores: the generator's state, the counts and the failures held."""
        return {
            "rng": self.rng.bit_generator.state,
            "counts": (self.flown, self.invalid, self.replayed),
            "failures": list(self.failures),
        }

    def load(self, state: dict) -> None:
        """Restores what :meth:`state` returned (then :meth:`restart` once the envs are reset)."""
        self.rng.bit_generator.state = state["rng"]
        self.flown, self.invalid, self.replayed = state["counts"]
        self.failures.clear()
        self.failures.extend(state["failures"])

    def replace(self, obs: np.ndarray, ended: np.ndarray, failed: np.ndarray | None = None) -> None:
        """Starts a mutant (or a replay) in a share of the ``ended`` envs, of which ``failed``
        failed; their rows of ``obs`` (normalised) and of the env's raw observation follow."""
        from ..config import ConfigError
        from . import adversarial

        if self.replay:
            self.failures.extend(self.flying[i] for i in (() if failed is None else failed) if self.flying[i])
            for i in ended:
                self.flying[i] = walls_gallery(self.env.unwrapped.course(i))
        for i in ended[self.rng.random(len(ended)) < self.share]:
            if self.failures and self.rng.random() < self.replay:
                self._start(i, self.failures[self.rng.integers(len(self.failures))], obs)
                self.flying[i], self.replayed = None, self.replayed + 1
                continue
            for _ in range(5):
                m = adversarial.mutant(self.parents[self.rng.integers(len(self.parents))], self.rng)
                if m is None:
                    continue
                try:
                    self._start(i, m["gallery"], obs)
                except ConfigError:
                    self.invalid += 1
                    continue
                self.flown += 1
                break

    def _start(self, i: int, gallery: dict, obs: np.ndarray) -> None:
        """Env ``i``'s next episode on ``gallery`` (a ``ConfigError`` if its walls cross)."""
        start_on(self.env, i, gallery, obs)
        if self.replay:
            self.flying[i] = gallery


def _pools(gallery: dict, cfg: ImitationConfig, seed: int, log) -> list[dict]:
    """Each iteration's pool of fresh galleries of ``gallery``'s generator; none if
    ``galleries_per_iteration`` is 0 or the env's galleries are not random (then said)."""
    if not cfg.galleries_per_iteration or not cfg.iterations:
        return []
    if gallery.get("kind") != "random":
        log(f"imitation: the env's galleries are {gallery.get('kind')!r}, not random: flown as they are")
        return []
    random = {k: v for k, v in gallery.items() if k != "kind"}
    seeds = stream_seeds(seed, cfg.iterations, "imitation")
    return [{"kind": "pool", "size": cfg.galleries_per_iteration, "seed": s, "random": random} for s in seeds]


def imitate(
    model, env, cfg: ImitationConfig, seed: int, out=None, log=print, evaluate=None, resume=False, progress=None
) -> list[dict]:
    """Run DAgger on ``model.policy`` in ``env`` (the run's ``VecNormalize``'d training env,
    updated in place: its observation statistics move as it steps). Returns one record per
    iteration: expert share, episodes and their success, dataset size, the student's loss on
    the dataset before and after fitting, env steps so far, seconds, and with ``evaluate`` (a
    callable of no argument) its held-out success after the fit.

    Every iteration starts by resetting every env from :func:`~vl_gym.lab.checkpoint.iteration_seeds`.
    With ``out`` (the run folder), each iteration's records go to TensorBoard in ``out/tb``
    and the whole state to ``out/imitation_checkpoint.pt`` (:mod:`vl_gym.lab.checkpoint`);
    with ``resume``, the run goes on from that checkpoint, ending exactly as if it had not
    stopped. ``progress``: a bar of the iterations (see :mod:`vl_gym.lab.progress`)."""
    import torch as th

    from ..baselines import CentreLinePlanner, OraclePlanner
    from .progress import bar

    rule_cfg = {"margin_m": cfg.margin_m, "lead_m": cfg.lead_m}
    if cfg.teacher == "centreline":
        expert = CentreLinePlanner(env, **rule_cfg)
    else:
        rule = {"rule_first": rule_cfg} if cfg.teacher == "rule_then_search" else {}
        expert = OraclePlanner(env, margin_m=cfg.margin_m, centring_weight=cfg.centring_weight, **rule)
    pools = _pools(env.unwrapped.config["gallery"], cfg, seed, log)
    mutants = None
    if cfg.mutant_share and cfg.iterations:
        # Of the episodes the hard levels leave, the share that makes mutant_share of them all.
        share = cfg.mutant_share / (1.0 - cfg.hard_share)
        mutants = Mutants(env, share, seed, replay=cfg.replay_failures)
    hard, search = None, None
    if cfg.hard_share and cfg.iterations:
        hard = HardLevels(env, seed, cfg.hard_candidates, cfg.hard_size, log)
        search = OraclePlanner(env, margin_m=cfg.margin_m, centring_weight=cfg.centring_weight, rule_first=rule_cfg)
    policy = model.policy
    rng = np.random.default_rng(seed)
    n = env.num_envs
    per_iter = max(1, cfg.steps_per_iteration // n)
    data_obs: list[np.ndarray] = []
    data_act: list[np.ndarray] = []
    history: list[dict] = []
    opt = th.optim.Adam(policy.parameters(), lr=cfg.learning_rate)
    updates = max(1, cfg.epochs * per_iter * n // cfg.batch_size)
    settings = {"imitation": asdict(cfg), "seed": seed, "num_envs": n}
    path = Path(out) / FILE if out is not None else None
    first = 0
    if resume and path is not None and path.exists():
        state = load_state(path, settings)
        first, history = state["iteration"], state["history"]
        data_obs, data_act = [state["obs"]], [state["actions"]]
        policy.load_state_dict(state["policy"])
        opt.load_state_dict(state["optimizer"])
        env.obs_rms, env.ret_rms = state["obs_rms"], state["ret_rms"]
        rng.bit_generator.state = state["rng"]
        if mutants:
            mutants.load(state["mutants"])
        if hard:
            hard.load(state["hard"])
        set_global_rng_states(state["global_rng"])
        log(f"imitation: resumed from {path} after iteration {first}/{cfg.iterations}")
    writer = _writer(out)
    with bar(cfg.iterations, "DAgger", progress, unit="iteration") as shown:
        shown.update(first)
        for it in range(first, cfg.iterations):
            t0 = time.perf_counter()
            beta = cfg.beta_decay**it
            if pools:
                env.unwrapped.set_gallery(pools[it])
            # Every iteration starts afresh from seeds of (seed, it): what it flies depends only on the checkpoint.
            env.unwrapped.seed(iteration_seeds(seed, it, n))
            obs = env.reset()
            if mutants:
                mutants.restart()
            on_hard = np.zeros(n, bool)
            episodes, successes = 0, 0
            for _ in range(per_iter):
                raw = env.get_original_obs()
                label, _ = expert.predict(raw)
                if on_hard.any():
                    label[on_hard] = search.predict(raw, active=on_hard)[0][on_hard]
                data_obs.append(raw.copy())
                data_act.append(label)
                mine, _ = model.predict(obs, deterministic=True)
                mine = np.clip(mine + cfg.noise_std * rng.standard_normal(mine.shape), -1, 1)
                use_expert = rng.random(n) < beta
                act = np.where(use_expert[:, None], label, mine).astype(np.float32)
                obs, _, dones, infos = env.step(act)
                ended = np.flatnonzero(dones)
                ok = np.array([bool(infos[i].get("is_success", False)) for i in ended], bool)
                episodes, successes = episodes + len(ended), successes + int(ok.sum())
                on_hard[ended] = False
                if hard and hard.levels:
                    for i in ended[rng.random(len(ended)) < cfg.hard_share]:
                        start_on(env, i, hard.draw(), obs)
                        on_hard[i] = True
                if mutants:
                    rest = ended[~on_hard[ended]]
                    mutants.replace(obs, rest, rest[~ok[~on_hard[ended]]])
            data_obs, data_act = [np.concatenate(data_obs)], [np.concatenate(data_act)]
            all_obs = env.normalize_obs(data_obs[0])
            before, loss = _fit(policy, opt, all_obs, data_act[0], updates, cfg.batch_size, rng)
            rec = {
                "iteration": it,
                "beta": beta,
                "episodes": episodes,
                "success": successes / max(episodes, 1),
                "samples": len(all_obs),
                "loss_before": before,
                "loss": loss,
                "env_steps": (it + 1) * per_iter * n,
            }
            if hard:
                rec["hard_levels"] = hard.refresh(Student(model, env))
            if evaluate:
                rec["eval_success"] = evaluate()
            rec["seconds"] = time.perf_counter() - t0
            if mutants:
                rec.update(mutant_episodes=mutants.flown, invalid_mutants=mutants.invalid, replays=mutants.replayed)
            history.append(rec)
            _scalars(writer, rec)
            if path is not None:
                state = {
                    "settings": settings,
                    "iteration": it + 1,
                    "history": history,
                    "obs": data_obs[0],
                    "actions": data_act[0],
                    "policy": policy.state_dict(),
                    "optimizer": opt.state_dict(),
                    "obs_rms": env.obs_rms,
                    "ret_rms": env.ret_rms,
                    "rng": rng.bit_generator.state,
                    "mutants": mutants.state() if mutants else None,
                    "hard": hard.state() if hard else None,
                    "global_rng": global_rng_states(),
                }
                save_state(path, state)
            shown.update(1)
            on_mutants = f" ({mutants.flown} on mutants, {mutants.replayed} replays so far)" if mutants else ""
            log(
                f"imitation {it + 1}/{cfg.iterations}: expert share {beta:.2f}, {episodes} episodes{on_mutants}, "
                f"success {rec['success']:.2f}, {rec['samples']} samples, loss {before:.4f} -> {loss:.4f}"
                + (f", held out {rec['eval_success']:.3f}" if evaluate else "")
                + f", {rec['seconds']:.0f} s"
            )
    if writer is not None:
        writer.close()
    if pools:
        env.unwrapped.set_gallery(None)
    if cfg.save_dataset and out is not None and data_obs:
        np.savez_compressed(
            Path(out) / "imitation_data.npz", obs=np.concatenate(data_obs), actions=np.concatenate(data_act)
        )
    with th.no_grad():
        policy.log_std.fill_(cfg.log_std)
    return history


def _writer(out):
    """A TensorBoard writer into ``out/tb/dagger`` (None without ``out``)."""
    if out is None:
        return None
    from torch.utils.tensorboard import SummaryWriter

    return SummaryWriter(str(Path(out) / "tb" / "dagger"))


SCALARS = ("loss_before", "loss", "success", "eval_success", "beta", "samples", "env_steps", "episodes")


def _scalars(writer, rec: dict) -> None:
    """One iteration's record as TensorBoard scalars ``dagger/<key>`` (the hard levels' counts as
    ``dagger/hard_levels/<key>``), at the env steps so far."""
    if writer is None:
        return
    step = rec["env_steps"]
    for key in SCALARS:
        if key in rec:
            writer.add_scalar(f"dagger/{key}", rec[key], step)
    for key, value in rec.get("hard_levels", {}).items():
        writer.add_scalar(f"dagger/hard_levels/{key}", value, step)
    writer.add_scalar("dagger/iteration", rec["iteration"], step)
    writer.flush()
