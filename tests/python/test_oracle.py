"""The search-based oracle: an upper bound in fact where the heuristic that sees the map is not."""

from __future__ import annotations

import numpy as np
import pytest

import vl_gym
from vl_gym.baselines import CentreLinePlanner, OraclePlanner, rollout


def offset_neck(half_width: float = 0.245, offset: float = 0.25) -> dict:
    """A hall 1.2 m wide, then a neck ``offset`` to its left behind ramps 0.3 m long, so that
    the centre line bends by 40 deg into it and out again (the default formation fits its
    ``half_width`` folded to 60 deg with 1.5 cm to spare)."""
    x0, x1 = 2.5, 4.0
    up = [[-1.0, 0.6], [x0 - 0.3, 0.6], [x0, offset + half_width], [x1, offset + half_width], [x1 + 0.3, 0.6]]
    lo = [[-1.0, -0.6], [x0 - 0.3, -0.6], [x0, offset - half_width], [x1, offset - half_width], [x1 + 0.3, -0.6]]
    centre = [[-0.5, 0.0], [x0 - 0.3, 0.0], [x0, offset], [x1, offset], [x1 + 0.3, 0.0], [6.5, 0.0]]
    return {
        "kind": "walls",
        "walls": [{"points": up + [[7.0, 0.6]], "solid": "left"}, {"points": lo + [[7.0, -0.6]], "solid": "right"}],
        "centerline": centre,
        "start_s": 0.5,
        "exit_s": 5.6,
    }


def test_the_oracle_passes_an_offset_neck_the_centre_line_heuristic_does_not():
    assert vl_gym.check_gallery(offset_neck())["passable"]
    env = vl_gym.GalleryEnv(gallery=offset_neck())
    flown = rollout(env, OraclePlanner(env), seed=0)
    assert flown["success"] and flown["collisions"] == 0, flown
    assert not rollout(env, CentreLinePlanner(env), seed=0)["success"]


def test_on_a_gallery_the_certificate_refuses_it_flies_the_fallback():
    # Too narrow at 60 deg: no path, so it flies as CentreLinePlanner does, and fails.
    env = vl_gym.GalleryEnv(gallery=offset_neck(half_width=0.2))
    assert not vl_gym.check_gallery(offset_neck(half_width=0.2), check={"max_lateral_m": 0.4})["passable"]
    ours, theirs = rollout(env, OraclePlanner(env), seed=0), rollout(env, CentreLinePlanner(env), seed=0)
    assert not ours["success"] and ours["steps"] == theirs["steps"]
    assert (ours["positions"] == theirs["positions"]).all()


def test_rule_first_flies_the_rule_where_it_passes_and_searches_where_it_does_not():
    # Where CentreLinePlanner passes nominally, the oracle with rule_first flies it exactly; on
    # the offset neck, which the rule fails, it searches and passes.
    rule = {"margin_m": 0.03}
    env = vl_gym.GalleryEnv(gallery="paper")
    ours = rollout(env, OraclePlanner(env, rule_first=rule), seed=0)
    theirs = rollout(env, CentreLinePlanner(env, **rule), seed=0)
    assert ours["success"] and ours["steps"] == theirs["steps"] and (ours["positions"] == theirs["positions"]).all()
    env = vl_gym.GalleryEnv(gallery=offset_neck())
    assert not rollout(env, CentreLinePlanner(env, **rule), seed=0)["success"]
    flown = rollout(env, OraclePlanner(env, rule_first=rule), seed=0)
    assert flown["success"] and flown["collisions"] == 0, flown
    # Disturbed, the rule is still tried nominally: the offset neck is searched all the same.
    env = vl_gym.GalleryEnv(gallery=offset_neck(), disturbances={"velocity_noise_mps": 0.02})
    assert rollout(env, OraclePlanner(env, rule_first=rule), seed=0)["success"]


def test_the_centre_line_speed_rule_lets_small_folds_pass_and_keeps_its_clearance():
    # Its speed rule once stopped the formation for any fold or shift left at the station it
    # was on; with the slack it flies on (the joint action finishes the fold), eating at most
    # the slack's share (half) of its 2 cm margin.
    from functools import partial

    from vl_gym.lab.rollout import run_batch

    galleries = [("suite:curve_90", 0), ("suite:slow_funnel", 0)]
    now, then = (
        run_batch(partial(CentreLinePlanner, **rule), {"config": {}}, 0, 2, galleries=galleries)[0]
        for rule in ({}, {"fold_slack_deg": 0.0, "shift_slack": 0.0})
    )
    for a, b in zip(now, then):
        assert a["success"] and b["success"] and a["collisions"] == 0
        assert a["time_to_exit_s"] < 0.92 * b["time_to_exit_s"], (a, b)
        assert a["min_clearance_m"] >= 0.01, a


def test_a_lead_finishes_the_rules_folds_before_the_neck():
    # On the paper's gallery the neck begins at x = 2: with lead_m the joint angle is down to
    # within 2 degrees of its least while the tip is lead_m further back, and the run still passes.
    def tip_x_when_folded(lead):
        env = vl_gym.GalleryEnv(gallery="paper")
        run = rollout(env, CentreLinePlanner(env, lead_m=lead), seed=0)
        assert run["success"] and run["collisions"] == 0, run
        theta = np.degrees(run["theta"][:, 0])
        first = int(np.argmax(theta <= theta.min() + 2.0))
        return run["positions"][first][:, 0].max()

    at, early = tip_x_when_folded(0.0), tip_x_when_folded(0.3)
    assert early < at - 0.2, (at, early)


def test_bad_settings_name_their_key():
    env = vl_gym.GalleryEnv(gallery="paper")
    for settings, key in [
        ({"margin_m": 1.0}, "planner.margin_m"),
        ({"coarse": {"step_s_m": 0.0}}, "planner.coarse.step_s_m"),
        ({"stop_weight": -1.0}, "planner.stop_weight"),
        ({"fold_slack_deg": 20.0}, "planner.fold_slack_deg"),
        ({"shift_slack": 1.5}, "planner.shift_slack"),
        ({"lead_m": 3.0}, "planner.lead_m"),
        ({"rule_first": {"fold_slack_deg": 20.0}}, "planner.rule_first.fold_slack_deg"),
    ]:
        planner = (
            CentreLinePlanner if next(iter(settings)) in ("fold_slack_deg", "shift_slack", "lead_m") else OraclePlanner
        )
        with pytest.raises(vl_gym.ConfigError) as e:
            planner(env, **settings)
        assert e.value.key == key


def test_the_oracle_answers_for_the_state_the_reference_is_in():
    # Another hand (a student, action noise) moves the reference: the oracle's action follows
    # from where the reference is, however often it is asked, and it still passes.
    env = vl_gym.GalleryEnv(gallery=offset_neck())
    oracle = OraclePlanner(env)
    entry = {a["name"]: i for i, a in enumerate(env.interface["action"])}
    obs, _ = env.reset(seed=0)
    for step in range(400):
        action, _ = oracle.predict(obs)
        if 20 <= step < 30:  # held back, then pushed sideways
            action = action.copy()
            action[entry["speed"]], action[entry["lateral"]] = -1.0, 0.8 if step < 25 else -0.8
        if step in (10, 30):
            again = [oracle.predict(obs)[0] for _ in range(3)]
            assert all(abs(a - again[0]).max() < 1e-3 for a in again), again
        obs, _, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            break
    assert info["success"] and info["collisions"] == 0, info


def test_centring_keeps_the_path_on_the_centre_line_where_it_can():
    # In a straight hall wider than the formation nothing asks the tip off the centre line:
    # with centring the oracle flies it there (without, it strays by 4.6 cm); the offset neck
    # still gets its offset.
    hall = {
        **offset_neck(),
        "walls": [
            {"points": [[-1.0, 0.6], [7.0, 0.6]], "solid": "left"},
            {"points": [[-1.0, -0.6], [7.0, -0.6]], "solid": "right"},
        ],
        "centerline": [[-0.5, 0.0], [6.5, 0.0]],
    }
    for gallery, off_centre in [(hall, False), (offset_neck(), True)]:
        env = vl_gym.GalleryEnv(gallery=gallery)
        flown = rollout(env, OraclePlanner(env, centring_weight=0.5), seed=0)
        # The arrow is symmetric about its axis: its agents' mean is on the axis.
        axis_y = abs(flown["positions"][:, :, 1].mean(axis=1)).max()
        assert flown["success"] and (axis_y > 0.15 if off_centre else axis_y < 0.01), axis_y


@pytest.mark.parametrize("planner", [OraclePlanner, CentreLinePlanner])
def test_only_the_active_rows_are_acted_for(planner):
    """``active``: the rows a rollout still counts get the actions they would get alone; the others
    zeros, and a row planned afresh when it is active again (as at its episode's start)."""
    import numpy as np

    vec = vl_gym.GalleryVectorEnv(4, config={"gallery": {"kind": "random", "difficulty": 0.5}})
    obs, _ = vec.reset(seed=5)
    everyone = planner(vec).predict(obs)[0]
    p = planner(vec)
    some = p.predict(obs, active=np.array([True, False, True, False]))[0]
    assert np.array_equal(some[[0, 2]], everyone[[0, 2]]) and not some[[1, 3]].any()
    for _ in range(5):  # rows 1 and 3 join mid-episode: planned then, from where they are
        obs, *_ = vec.step(everyone)
    later = planner(vec).predict(obs)[0]
    assert np.array_equal(p.predict(obs)[0][[1, 3]], later[[1, 3]])
    with pytest.raises(vl_gym.ConfigError, match="active: has 3 entries for 4 rows"):
        p.predict(obs, active=np.ones(3, bool))


def pillar_hall(near: float) -> dict:
    """A hall 1.4 m wide with a box pillar 0.8 m long from 0.2 m off its lower wall up to
    ``near`` (m, + left of the centre line): a way of 0.7 − ``near`` above it, 0.2 m below."""
    pillar = [[2.9, -0.5], [3.3, -0.5], [3.3, near], [2.5, near], [2.5, -0.5], [2.9, -0.5]]
    return {
        "kind": "walls",
        "walls": [
            {"points": [[-1.0, 0.7], [7.0, 0.7]], "solid": "left"},
            {"points": [[-1.0, -0.7], [7.0, -0.7]], "solid": "right"},
            {"points": pillar, "solid": "left"},
        ],
        "centerline": [[-0.5, 0.0], [6.5, 0.0]],
        "start_s": 0.5,
        "exit_s": 5.5,
    }


def test_a_pillar_leaving_a_way_is_certified_and_flown_and_one_closing_it_is_refused():
    # 0.6 m above the pillar holds the default formation (0.46 m across folded to 60 deg).
    cert = vl_gym.check_gallery(pillar_hall(0.1))
    assert cert["passable"] and cert["margin_m"] >= 0.02, cert["margin_m"]
    # The path goes above the pillar: with the tip (the path's point) past its middle, the
    # formation trailing beside it is well left of its top edge.
    beside = [p for p in cert["path"] if 3.0 <= p["s"] <= 3.6]
    assert beside and min(p["lateral_m"] for p in beside) > 0.3, beside
    env = vl_gym.GalleryEnv(gallery=pillar_hall(0.1))
    flown = rollout(env, OraclePlanner(env), seed=0)
    assert flown["success"] and flown["collisions"] == 0, flown
    # Every agent alongside the pillar flew above it, clear of its top edge by its radius.
    p = flown["positions"].reshape(-1, 2)
    alongside = p[(p[:, 0] > 2.5 - 0.03) & (p[:, 0] < 3.3 + 0.03)]
    assert len(alongside) > 50 and alongside[:, 1].min() > 0.1 + 0.03, alongside[:, 1].min()
    # 0.4 m above and 0.2 m below: no way for the folded formation.
    shut = vl_gym.check_gallery(pillar_hall(0.3))
    assert not shut["passable"] and shut["path"] == [] and 2.0 < shut["bottleneck"]["s"] < 3.5, shut["bottleneck"]
