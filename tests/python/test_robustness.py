"""The robustness study: conditions, the formation error it reads, and a small run end to end."""

import json

import numpy as np
import pytest

from vl_gym.lab.robustness import FAULTS, SEVERITIES, conditions, study
from vl_gym.scenarios import load_scenario, run_scenario


def test_every_fault_class_has_three_severities_and_validates():
    assert [c[0] for c in conditions()][0] == "none" and len(conditions()) == 1 + 3 * len(FAULTS)
    base = load_scenario("gallery_2link")
    for fault, levels in FAULTS.items():
        assert len(levels) == len(SEVERITIES), fault
        for d in levels:
            load_scenario({**base, "disturbances": d})  # a bad key or value would raise, naming it


def test_formation_error_is_the_shape_not_the_pose():
    base = load_scenario("gallery_2link")
    nominal = run_scenario(base)
    assert nominal.formation_error[nominal.t >= 2].max() < 1e-6
    # A drift pushes every agent alike: the pose lags, the shape does not.
    drift = run_scenario({**base, "disturbances": {"drift_mps": [0.0, 0.05]}})
    assert drift.tracking_max[drift.t >= 2].max() > 4e-3 > 1e-6 > drift.formation_error[drift.t >= 2].max()
    # Late joint-angle broadcasts: the shape lags the command, more the later they are.
    late = [
        run_scenario({**base, "disturbances": {"broadcast_delay_s": d}}).formation_error.max() for d in (0.1, 0.3, 0.6)
    ]
    assert late[0] < late[1] < late[2] and late[0] > 5e-3


@pytest.mark.filterwarnings("ignore")
def test_a_small_study_writes_its_report(tmp_path):
    report = study((), tmp_path, galleries=["wide_open"], seeds=1, scenario_seeds=1)
    result = json.loads((tmp_path / "robustness.json").read_text())
    assert set(result["suite_success"]) == {"geometric", "oracle"}
    assert len(result["suite_success"]["oracle"]) == len(conditions())
    assert result["suite_success"]["oracle"]["none/-"] == 1.0
    fe = result["scenario"]["formation_error_m"]["linkage"]
    assert fe["none/-"] < 1e-6 < fe["velocity_noise/high"] < 0.02
    assert np.isfinite([v for t in result["scenario"].values() for m in t.values() for v in m.values()]).all()
    assert (tmp_path / "robustness_success.png").stat().st_size > 0 and "| condition |" in report.read_text()


def test_disturbance_scale_draws_each_episode_from_the_env_rng():
    import vl_gym

    faults = {"velocity_noise_mps": 0.05, "broadcast_delay_s": 0.3, "dropout_prob": 0.05}
    env = vl_gym.GalleryEnv(gallery="paper", disturbances=faults, randomize={"disturbance_scale": [0.0, 1.0]})
    stop = np.array([0.5, 0, 0, -1], np.float32)

    def episode(seed):
        env.reset(seed=seed)
        return [env.step(stop)[0] for _ in range(30)]

    a, b, again = episode(0), episode(1), episode(0)
    np.testing.assert_array_equal(np.array(a), np.array(again))
    assert not np.array_equal(np.array(a), np.array(b))
    with pytest.raises(vl_gym.ConfigError, match="randomize.disturbance_scale"):
        vl_gym.GalleryEnv(randomize={"disturbance_scale": [0.5, 2.0]})


@pytest.mark.parametrize("planner", ["geometric", "oracle"])
def test_planners_that_follow_their_agents_survive_a_speed_limit(planner):
    # Agents limited to 0.3 m/s behind a 0.4 m/s plan: flying on tears the shape in the bend,
    # slowing while the agents trail their placeholders does not; nominal runs are unchanged.
    from vl_gym.lab.evaluate import EVAL_SEED, PLANNERS
    from vl_gym.lab.rollout import run_batch

    def run(follow, disturbances):
        kw = {"gallery": "suite:curve_45", "disturbances": disturbances}
        rows, _ = run_batch(lambda env: PLANNERS[planner](env, follow=follow), kw, EVAL_SEED, 1)
        return rows[0]

    limited = {"speed_limit_mps": 0.3}
    assert run(True, limited)["success"] == 1.0
    assert run(False, limited)["collisions"] > 0
    nominal = [run(f, {}) for f in (True, False)]
    assert nominal[0] == nominal[1] and nominal[0]["success"] == 1.0


@pytest.mark.filterwarnings("ignore")
def test_the_study_without_following_shows_what_following_buys(tmp_path):
    study((), tmp_path, galleries=["curve_45"], seeds=1, scenario_seeds=1, follow=False)
    result = json.loads((tmp_path / "robustness.json").read_text())
    geo = result["suite_success"]["geometric"]
    assert result["follow"] is False and geo["none/-"] == 1.0 and geo["limits/mid"] == 0.0
    assert result["suite_failures"]["geometric"]["limits/mid"] == ["curve_45 (0)"]
    assert "none/-" not in result["suite_failures"]["geometric"]
    report = (tmp_path / "report.md").read_text()
    assert "--no-follow" in report and "limits/mid: curve_45 (0)" in report
