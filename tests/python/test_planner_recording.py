"""The core's planners against the Python planners they replaced: the actions of 126 seeded
episodes flown by each Python planner (``tests/fixtures/planners.npz``, see
``tests/fixtures/record_planners.py``) are replayed, and at every state on the way the core
planner is asked again.

PaperSchedule and GeometricPlanner reproduce every action bit for bit. The oracle projects the
tip onto the centre line with the course's own projection (the Python copy did it in float64
from the vertices; the course stores segment lengths and directions as float32), so a few of
its actions differ in the last bits: at most 1e-5 here."""

import sys
from pathlib import Path

import numpy as np
import pytest

FIXTURES = Path(__file__).resolve().parents[1] / "fixtures"
sys.path.insert(0, str(FIXTURES))
from record_planners import PLANNERS, env_for  # noqa: E402

RECORDING = np.load(FIXTURES / "planners.npz")
EPISODES = [e.split("|") for e in RECORDING["episodes"]]


def replay(planner: str) -> tuple[int, int, float]:
    """(identical action values, all action values, largest difference) over the recording."""
    same = total = 0
    worst = 0.0
    for e, (config, gallery, seed) in enumerate(EPISODES):
        env = env_for(config, gallery)
        policy = PLANNERS[planner](env)
        obs, _ = env.reset(seed=int(seed))
        for recorded in RECORDING[f"{planner}/{e}"]:
            action, _ = policy.predict(obs)
            same += int((action.view(np.uint32) == recorded.view(np.uint32)).sum())
            total += action.size
            worst = max(worst, float(np.abs(action - recorded).max()))
            obs, *_ = env.step(recorded)
    return same, total, worst


@pytest.mark.parametrize("planner", ["paper", "geometric"])
def test_observation_planners_reproduce_every_recorded_action_bit_for_bit(planner):
    same, total, worst = replay(planner)
    assert total > 100_000 and same == total, f"{total - same} of {total} differ, by up to {worst}"


def test_the_oracle_reproduces_its_recorded_actions_within_float32_rounding_of_the_course():
    same, total, worst = replay("oracle")
    assert total > 100_000 and same >= 0.995 * total and worst <= 1e-5, (same, total, worst)
