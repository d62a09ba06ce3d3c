"""A certified curriculum of the student's own failures, for DAgger (ACCEL / PLR style).

After each fit, :class:`HardLevels` looks for galleries the student fails: certified mutants of
the training generator's galleries (drawn from the run's ``"imitation"`` streams, which no
evaluation draws from; never the suite's), and edits of the levels it already holds (one more
mutation, kept when the certificate still passes it). The student flies every candidate
nominally; the ``size`` it does worst on (a failure first, then the least clearance) are kept.
In the next iteration a share of the episodes fly those levels, and there the teacher is the
search oracle (flying CentreLinePlanner's rule wherever the rule passes, its searched path
where it does not), since the heuristic fails many of them: the student learns from its own
failures what an upper bound does there.
"""

from __future__ import annotations

import time

import numpy as np

from . import adversarial
from .rollout import run_batch
from .seeds import stream_seeds


class HardLevels:
    """The levels the student does worst on, renewed by :meth:`refresh`.

    ``env`` is the run's training env (its config, less the gallery and the randomisation, is
    what the levels are certified and flown in), ``candidates`` the fresh certified mutants
    each refresh tries besides the edits of the held levels, ``size`` how many are kept."""

    def __init__(self, env, seed: int, candidates: int = 48, size: int = 32, log=print):
        cfg = env.unwrapped.config
        gallery = cfg["gallery"]
        generator = gallery.get("random", {}) if gallery.get("kind") == "pool" else gallery
        self.env_kwargs = {k: v for k, v in cfg.items() if k not in ("gallery", "randomize", "disturbances")}
        self.parents = adversarial.parents(self.env_kwargs, [], max(candidates // 4, 12), seed, "imitation", generator)
        # The second of the streams (Mutants draws from the first).
        self.rng = np.random.default_rng(stream_seeds(seed, 2, "imitation")[1])
        self.candidates, self.size, self.log = candidates, size, log
        self.levels: list[dict] = []  # each {"gallery", "parent", "moves", "score"}

    def _certified(self, drafts: list[dict]) -> list[dict]:
        found = adversarial.margins([d["gallery"] for d in drafts], self.env_kwargs)
        return [d for d, m in zip(drafts, found) if m is not None]

    def refresh(self, make_student) -> dict:
        """Fresh certified mutants and edits of the held levels, flown by ``make_student(env)``'s
        policy with every held level; keeps the ``size`` worst. Returns what it found."""
        t0 = time.perf_counter()
        edits = []
        for lv in self.levels:
            child = adversarial.mutant((lv["parent"], lv["gallery"]), self.rng)
            if child:
                edits.append({**child, "moves": lv["moves"] + child["moves"]})
        # Drafts are certified a round at a time, so that the certificate's threads share each.
        fresh = []
        for _ in range(3):
            want = self.candidates - len(fresh)
            if want <= 0:
                break
            picks = [self.parents[self.rng.integers(len(self.parents))] for _ in range(want)]
            fresh += self._certified([m for m in (adversarial.mutant(p, self.rng) for p in picks) if m])
        pool = self.levels + fresh + self._certified(edits)
        if not pool:
            return {"levels": 0, "failed": 0, "seconds": time.perf_counter() - t0}
        rows = run_batch(make_student, self.env_kwargs, 0, len(pool), galleries=[(m["gallery"], 0) for m in pool])[0]
        score = np.array([r["min_clearance_m"] if r["success"] else -1.0 for r in rows])
        worst = np.argsort(score, kind="stable")[: self.size]
        self.levels = [{**pool[i], "score": float(score[i])} for i in worst]
        failed = int(sum(lv["score"] < 0 for lv in self.levels))
        out = {"levels": len(self.levels), "failed": failed, "tried": len(pool), "seconds": time.perf_counter() - t0}
        self.log(
            f"hard levels: {failed} of {len(pool)} certified candidates failed by the student, "
            f"{len(self.levels)} kept, {out['seconds']:.0f} s"
        )
        return out

    def state(self) -> dict:
        """What :meth:`load` restores (for a checkpoint): the generator's state and the levels held."""
        return {"rng": self.rng.bit_generator.state, "levels": list(self.levels)}

    def load(self, state: dict) -> None:
        """Restores what :meth:`state` returned."""
        self.rng.bit_generator.state, self.levels = state["rng"], list(state["levels"])

    def draw(self) -> dict | None:
        """One held level's gallery, uniformly; ``None`` while none is held."""
        return self.levels[self.rng.integers(len(self.levels))]["gallery"] if self.levels else None


def start_on(env, i: int, gallery: dict, obs: np.ndarray) -> None:
    """Env ``i`` of the ``VecNormalize``'d ``env`` starts its next episode on ``gallery`` now; its
    row of ``obs`` (normalised) and of the raw observation follow (a ``ConfigError`` if the
    gallery's walls cross)."""
    batch = env.unwrapped.batch
    batch.reset_one(i, gallery)
    env.old_obs[i] = batch.obs[i]
    obs[i] = env.normalize_obs(batch.obs[i])


class Student:
    """The policy being trained as a planner over raw observations, normalised as the training
    env normalises them (``make(env)`` form for :func:`~vl_gym.lab.rollout.run_batch`)."""

    def __init__(self, model, train_env):
        self.model, self.train_env = model, train_env

    def __call__(self, env):
        return self

    def predict(self, obs, deterministic: bool = True):
        return self.model.predict(self.train_env.normalize_obs(np.asarray(obs, np.float32)), deterministic=True)


def replay_callback(share: float, every_steps: int, candidates: int, size: int, seed: int, log=print):
    """An SB3 callback that flies the hard levels in RL (PLR style): every ``every_steps`` env
    steps the levels are renewed against the policy being trained, and ``share`` of the
    episodes that end start on one of them instead of the generator's next gallery."""
    from stable_baselines3.common.callbacks import BaseCallback

    class LevelReplay(BaseCallback):
        def _on_training_start(self) -> None:
            self.hard = HardLevels(self.training_env, seed, candidates, size, log)
            # The third of the run's imitation streams (Mutants and HardLevels draw the first two).
            self.rng = np.random.default_rng(stream_seeds(seed, 3, "imitation")[2])
            self.due = self.num_timesteps

        def _on_step(self) -> bool:
            env = self.training_env
            if self.num_timesteps >= self.due:
                found = self.hard.refresh(Student(self.model, env))
                self.logger.record("hard_levels/failed", found["failed"])
                self.logger.record("hard_levels/levels", found["levels"])
                self.due = self.num_timesteps + every_steps
            ended = np.flatnonzero(self.locals["dones"])
            # SB3 keeps new_obs as the next step's observation: a restarted row follows there.
            for i in ended[self.rng.random(len(ended)) < share] if self.hard.levels else ():
                start_on(env, i, self.hard.draw(), self.locals["new_obs"])
            return True

    return LevelReplay()
