"""The analytic planners against their recording: the actions of 126 seeded episodes flown by
each planner (``tests/fixtures/planners.npz``, see ``tests/fixtures/record_planners.py``) are
replayed, and at every state on the way the planner is asked again and must answer bit for bit.
The recording was first made by the Python planners the core's replaced (the core matched them
to the bit, CentreLinePlanner within float32 rounding); it was made again by the core's when
the reference's speed came to be limited as a vector, which changed every episode."""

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


@pytest.mark.parametrize("planner", ["paper", "geometric", "centreline"])
def test_planners_reproduce_every_recorded_action_bit_for_bit(planner):
    same, total, worst = replay(planner)
    assert total > 100_000 and same == total, f"{total - same} of {total} differ, by up to {worst}"


@pytest.mark.parametrize(
    "config",
    [
        {"linkage": {"n_agents": 5, "links": [{"agents": [0, 1, 2, 3, 4], "spacing_m": 0.1}]}},
        {"sensing": {"stations_m": [0.5]}},
        {"sensing": {"stations_m": [0.6, 1.2]}},
        {"limits": {"max_lateral_mps": 0.0, "max_heading_rate_deg": 0.0}},
    ],
    ids=["one link", "one station", "none near", "zero limits"],
)
def test_every_planner_acts_finitely_on_envs_the_python_planners_failed_on(config):
    from vl_gym import GalleryEnv

    env = GalleryEnv(gallery="paper", **config)
    for planner in PLANNERS.values():
        policy = planner(env)
        obs, _ = env.reset(seed=0)
        for _ in range(20):
            action, _ = policy.predict(obs)
            assert action.shape == env.action_space.shape and np.isfinite(action).all()
            obs, _, terminated, truncated, _ = env.step(action)
            if terminated or truncated:
                break


def test_bad_settings_and_observations_are_refused_by_name():
    from vl_gym import ConfigError, GalleryEnv
    from vl_gym.baselines import GeometricPlanner, OraclePlanner

    env = GalleryEnv(gallery="paper")
    with pytest.raises(ConfigError, match="margin") as e:
        GeometricPlanner(env, margin_m=-1.0)
    assert e.value.key == "planner.margin_m"
    with pytest.raises(ConfigError) as e:
        OraclePlanner(env, horizon=3.0)
    assert e.value.key.startswith("planner") and "horizon" in str(e.value)
    assert GeometricPlanner(env, slow_mps=0.1).settings["slow_mps"] == 0.1
    with pytest.raises(ValueError, match="expected"):
        GeometricPlanner(env).predict(np.zeros(7))
    obs, _ = env.reset(seed=0)
    with pytest.raises(ValueError, match="2 rows for 1 envs"):
        OraclePlanner(env).predict(np.stack([obs, obs]))
