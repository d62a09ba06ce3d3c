"""The time bound is one: no planner, nor a policy that crabs at full speed, exits sooner than the
shortest way from start to exit over the reference's top speed."""

import numpy as np
import pytest

from vl_gym import baselines
from vl_gym.config import suite_galleries
from vl_gym.lab.rollout import run_batch

RANDOM = {"gallery": {"kind": "random", "difficulty": 0.25, "difficulty_max": 1.0}}


class Crab:
    """Full forward and full lateral speed, the lateral towards the centre line: the fastest the
    action space moved the reference before its speed was limited as a vector."""

    def __init__(self, env):
        self.n = env.action_space.shape[0]

    def predict(self, obs, deterministic=True):
        act = np.zeros((len(obs), self.n), np.float32)
        act[:, 0] = 1.0
        act[:, 1] = np.where(obs[:, 1] > 0, -1.0, 1.0)  # column 1 is the lateral offset
        return act, None


PLANNERS = {
    "paper": baselines.PaperSchedule,
    "geometric": baselines.GeometricPlanner,
    "centreline": baselines.CentreLinePlanner,
    "oracle": baselines.OraclePlanner,
    "crab": Crab,
}


@pytest.mark.parametrize("name", PLANNERS)
def test_no_planner_exits_sooner_than_the_time_bound(name):
    suite = [(f"suite:{g}", 0) for g in suite_galleries()]
    rows = run_batch(PLANNERS[name], {}, 0, len(suite), galleries=suite)[0]
    rows += run_batch(PLANNERS[name], RANDOM, 7_000, 24)[0]
    passed = [r for r in rows if r["success"]]
    assert passed, f"{name} passed nothing: the check would be empty"
    ratio = np.array([r["time_to_exit_s"] / r["bound_s"] for r in passed])
    assert ratio.min() >= 1.0 - 1e-9, f"{name} beat the bound: {ratio.min():.4f}"


def test_the_bound_is_the_length_on_a_straight_course_and_shorter_on_a_bend():
    import vl_gym

    straight = vl_gym.GalleryEnv(gallery="suite:wide_open").course
    assert straight["shortest_way_m"] == pytest.approx(straight["exit_s"] - straight["start_s"], abs=1e-6)
    bend = vl_gym.GalleryEnv(gallery="suite:curve_90").course
    assert bend["shortest_way_m"] < bend["exit_s"] - bend["start_s"] - 0.05
