"""A difficulty curriculum for RL on random galleries: training starts on easy galleries and
the hardest difficulty drawn grows as the policy masters what it has.

The run's random gallery draws its difficulty from ``[difficulty, hi]``; ``hi`` starts at
``start`` and rises by ``step`` whenever the success rate over the last ``window`` training
episodes reaches ``promote_at``, until it reaches the gallery's own ``difficulty_max`` (or
``difficulty``). The range only widens, so easy galleries stay in the mix.

With ``hard_share`` > 0, RL also replays the certified levels the policy does worst on
(:func:`vl_gym.lab.hard_levels.replay_callback`), renewed every ``hard_every_steps``.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..config import config_error


@dataclass
class CurriculumConfig:
    """``enabled`` switches it on (random galleries only); see the module docstring."""

    enabled: bool = False
    start: float = 0.3
    step: float = 0.1
    promote_at: float = 0.85
    window: int = 200
    hard_share: float = 0.0
    hard_every_steps: int = 200_000
    hard_candidates: int = 48
    hard_size: int = 32

    def validate(self, gallery: dict[str, Any]) -> None:
        """A ``ConfigError`` naming ``curriculum.<key>`` if a value is out of range, or ``curriculum`` if it is
        enabled on a ``gallery`` config that is not random."""
        if not isinstance(self.enabled, bool):
            raise config_error("curriculum.enabled", f"must be true or false, got {self.enabled!r}")
        for key, lo, hi in (("start", 0.0, 1.0), ("step", 1e-3, 1.0), ("promote_at", 0.0, 1.0)):
            v = getattr(self, key)
            if not isinstance(v, (int, float)) or not lo <= v <= hi:
                raise config_error(f"curriculum.{key}", f"must be in [{lo}, {hi}], got {v!r}")
        for key in ("window", "hard_every_steps", "hard_candidates", "hard_size"):
            v = getattr(self, key)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise config_error(f"curriculum.{key}", f"must be a positive integer, got {v!r}")
        if not isinstance(self.hard_share, (int, float)) or not 0 <= self.hard_share <= 1:
            raise config_error("curriculum.hard_share", f"must be in [0, 1], got {self.hard_share!r}")
        if self.enabled and gallery.get("kind") != "random":
            raise config_error(
                "curriculum", f"needs a random gallery (kind = 'random'), got kind {gallery.get('kind')!r}"
            )


def difficulty_range(gallery: dict[str, Any]) -> tuple[float, float]:
    lo = float(gallery.get("difficulty", 0.5))
    return lo, float(gallery.get("difficulty_max") or lo)


def make_callback(cfg: CurriculumConfig, gallery: dict[str, Any]):
    """An SB3 callback driving ``cfg`` over the training env's random ``gallery`` config."""
    from stable_baselines3.common.callbacks import BaseCallback

    lo, top = difficulty_range(gallery)

    class DifficultyCurriculum(BaseCallback):
        def __init__(self):
            super().__init__()
            self.hi = min(max(cfg.start, lo), top)
            self.outcomes: deque[bool] = deque(maxlen=cfg.window)  # the last `window` episodes

        def _apply(self) -> None:
            self.training_env.unwrapped.set_gallery({**gallery, "difficulty": lo, "difficulty_max": self.hi})
            self.outcomes.clear()
            if self.verbose:
                print(f"curriculum: difficulty in [{lo:.2f}, {self.hi:.2f}] at {self.num_timesteps} steps")

        def _on_training_start(self) -> None:
            self._apply()

        def _on_step(self) -> bool:
            infos, dones = self.locals["infos"], self.locals["dones"]
            self.outcomes.extend(bool(infos[i].get("is_success", False)) for i in np.flatnonzero(dones))
            if len(self.outcomes) == cfg.window:
                if np.mean(self.outcomes) >= cfg.promote_at and self.hi < top:
                    self.hi = min(top, self.hi + cfg.step)
                    self._apply()
            self.logger.record("curriculum/difficulty_max", self.hi)
            return True

    return DifficultyCurriculum()
