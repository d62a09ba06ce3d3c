"""The gallery environments: Gymnasium and SB3 contracts, determinism, errors, baselines."""

import copy
import math
import pickle

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import vl_gym
import vl_gym.sb3
from vl_gym.baselines import GeometricPlanner, PaperSchedule, rollout


def _random_actions(space, n, seed=0):
    rng = np.random.default_rng(seed)
    return [rng.uniform(-1, 1, space.shape).astype(np.float32) for _ in range(n)]


def test_gymnasium_checker_passes():
    from gymnasium.utils.env_checker import check_env

    check_env(gym.make("vl_gym/Gallery-v0").unwrapped, skip_render_check=False)
    check_env(gym.make("vl_gym/Gallery3Link-v0", render_mode="rgb_array").unwrapped)


def test_sb3_checker_passes():
    from stable_baselines3.common.env_checker import check_env

    check_env(vl_gym.GalleryEnv(), warn=True)
    check_env(vl_gym.GalleryEnv(linkage="3link", gallery="paper"), warn=True)


def test_spaces_and_info():
    env = gym.make("vl_gym/Gallery-v0")
    assert env.action_space == gym.spaces.Box(-1, 1, (4,), np.float32)
    obs, info = env.reset(seed=3)
    assert obs.dtype == np.float32 and env.observation_space.contains(obs)
    assert len(env.unwrapped.observation_names) == obs.shape[0]
    assert set(vl_gym.INFO_KEYS) <= set(info)
    obs, r, term, trunc, info = env.step(env.action_space.sample())
    parts = sum(info[k] for k in vl_gym.INFO_KEYS if k.startswith("reward_"))
    assert r == pytest.approx(parts)
    assert gym.make("vl_gym/Gallery3Link-v0").action_space.shape == (5,)


def test_same_seed_same_gallery_and_episode():
    a, b = vl_gym.GalleryEnv(), vl_gym.GalleryEnv()
    oa, _ = a.reset(seed=11)
    ob, _ = b.reset(seed=11)
    assert a.course["walls"] == b.course["walls"]
    np.testing.assert_array_equal(oa, ob)
    for act in _random_actions(a.action_space, 30):
        ra, rb = a.step(act), b.step(act)
        np.testing.assert_array_equal(ra[0], rb[0])
        assert ra[1:4] == rb[1:4]
        if ra[2] or ra[3]:
            break
    a.reset(seed=12)
    assert a.course["walls"] != b.course["walls"]


def test_difficulty_and_explicit_galleries():
    easy, hard = vl_gym.GalleryEnv(difficulty=0.0), vl_gym.GalleryEnv(difficulty=1.0)
    easy.reset(seed=1)
    hard.reset(seed=1)
    assert easy.course["walls"] != hard.course["walls"]
    paper = vl_gym.GalleryEnv(gallery="paper")
    paper.reset()
    walls = paper.course
    explicit = {
        "walls": [{"points": w, "solid": s} for w, s in zip(walls["walls"], ["left", "right"])],
        "centerline": walls["centerline"],
        "start_s": walls["start_s"],
        "exit_s": walls["exit_s"],
    }
    env = vl_gym.GalleryEnv(gallery=explicit)
    o1, _ = env.reset(seed=0)
    o2, _ = paper.reset(seed=0)
    np.testing.assert_array_equal(o1, o2)
    # Per-episode gallery through reset options, then back to the configured one.
    env = vl_gym.GalleryEnv()
    env.reset(seed=0, options={"gallery": "paper"})
    assert env.course["walls"] == walls["walls"]
    env.reset(seed=0)
    assert env.course["walls"] != walls["walls"]


@pytest.mark.parametrize(
    "bad, what",
    [
        (np.array([0, np.nan, 0, 0], np.float32), "finite"),
        (np.array([np.inf, 0, 0, 0], np.float32), "finite"),
        (np.zeros(3, np.float32), "shape"),
        (np.zeros((1, 4), np.float32), "shape"),
        (np.zeros(4, np.int64), "dtype"),
        (np.array(["a", "b", "c", "d"]), "dtype"),
    ],
)
def test_bad_actions_raise_and_change_nothing(bad, what):
    env = vl_gym.GalleryEnv(gallery="paper")
    env.reset(seed=0)
    env.step(np.full(4, 0.3, np.float32))
    before = env.state
    with pytest.raises(ValueError, match=what):
        env.step(bad)
    after = env.state
    np.testing.assert_array_equal(before["positions"], after["positions"])
    assert before["elapsed_steps"] == after["elapsed_steps"]


@pytest.mark.parametrize(
    "kwargs, key",
    [
        ({"frame_skip": 0}, "frame_skip"),
        ({"dt": -0.01}, "dt"),
        ({"difficulty": 2.0}, "gallery.difficulty"),
        ({"reward": {"progess": 1.0}}, "reward"),
        ({"limits": {"theta_min_deg": 0.0}}, "limits.theta_min_deg"),
        ({"speed": 3}, "speed"),
        ({"gallery": "moon"}, "gallery"),
        ({"linkage": "4link"}, "linkage"),
        ({"gallery": "paper", "difficulty": 0.3}, "difficulty"),
        ({"sensing": {"stations_m": [0.5, 0.0]}}, "sensing.stations_m"),
        ({"reward": {"clearance_margin_m": 0.3}}, "reward.clearance_margin_m"),
    ],
)
def test_bad_kwargs_name_the_key(kwargs, key):
    with pytest.raises(ValueError) as e:
        vl_gym.GalleryEnv(**kwargs)
    assert key in str(e.value), str(e.value)


def test_pickle_roundtrip_reproduces_episode():
    env = vl_gym.GalleryEnv(difficulty=0.7)
    clone = pickle.loads(pickle.dumps(env))
    oa, _ = env.reset(seed=5)
    ob, _ = clone.reset(seed=5)
    np.testing.assert_array_equal(oa, ob)
    act = np.array([0.5, 0.1, 0.0, -0.2], np.float32)
    np.testing.assert_array_equal(env.step(act)[0], clone.step(act)[0])


def test_vector_env_matches_single_envs_and_threads():
    # Enough envs for the threads to share the batch; one thread runs it on the calling thread.
    n, steps = 20, 60
    acts = _random_actions(gym.spaces.Box(-1, 1, (n, 4)), steps, seed=1)
    singles = [vl_gym.GalleryEnv() for _ in range(n)]
    obs_s = np.stack([e.reset(seed=100 + i)[0] for i, e in enumerate(singles)])
    runs = {}
    for threads in (1, 2, 3):
        v = gym.make_vec("vl_gym/Gallery-v0", num_envs=n, vectorization_mode="vector_entry_point", num_threads=threads)
        assert v.unwrapped.num_threads == threads
        o, _ = v.reset(seed=100)
        hist = [o]
        rews = []
        for a in acts:
            o, r, te, tr, _ = v.step(a)
            hist.append(o)
            rews.append(r)
        runs[threads] = (np.array(hist), np.array(rews))
    for threads in (2, 3):
        np.testing.assert_array_equal(runs[1][0], runs[threads][0])
        np.testing.assert_array_equal(runs[1][1], runs[threads][1])
    np.testing.assert_array_equal(runs[1][0][0], obs_s)
    # NEXT_STEP autoreset in the single envs, by hand.
    done = np.zeros(n, bool)
    for k, a in enumerate(acts):
        for i, e in enumerate(singles):
            if done[i]:
                o, _ = e.reset()
                r, done[i] = 0.0, False
            else:
                o, r, te, tr, _ = e.step(a[i])
                done[i] = te or tr
            np.testing.assert_array_equal(o, runs[1][0][k + 1][i])
            assert r == runs[1][1][k][i]


def test_vector_env_contract():
    v = gym.make_vec(
        "vl_gym/Gallery-v0",
        num_envs=4,
        vectorization_mode="vector_entry_point",
        autoreset_mode="SameStep",
        max_episode_steps=20,
    )
    assert v.metadata["autoreset_mode"] == AutoresetMode.SAME_STEP
    assert v.unwrapped.config["max_episode_steps"] == 20
    o, info = v.reset(seed=[1, 2, 3, None])
    assert o.dtype == np.float32 and o.shape == (4, v.single_observation_space.shape[0])
    ended = False
    for _ in range(25):
        o, r, te, tr, info = v.step(np.zeros((4, 4), np.float32))
        assert r.dtype == np.float64 and te.dtype == np.bool_ and tr.dtype == np.bool_
        assert info["min_clearance"].shape == (4,) and info["_min_clearance"].all()
        if (te | tr).any():
            assert info["_final_obs"].tolist() == (te | tr).tolist()
            i = int(np.flatnonzero(te | tr)[0])
            assert info["final_obs"][i].shape == o[i].shape
            assert "success" in info["final_info"]
            ended = True
    assert ended, "a 20-step limit must end some episode within 25 steps"
    with pytest.raises(ValueError, match="shape"):
        v.step(np.zeros((3, 4), np.float32))
    with pytest.raises(ValueError, match="finite"):
        v.step(np.full((4, 4), np.nan, np.float32))


def test_reset_mask():
    v = vl_gym.GalleryVectorEnv(num_envs=3, autoreset_mode="disabled")
    o, _ = v.reset(seed=0)
    o1, *_ = v.step(np.zeros((3, 4), np.float32))
    mask = np.array([True, False, False])
    o2, info = v.reset(options={"reset_mask": mask})
    np.testing.assert_array_equal(o2[1:], o1[1:])
    assert info["_success"].tolist() == mask.tolist()
    for bad, err, msg in [
        (np.array([1, 0, 0]), TypeError, "bool"),
        (np.ones(2, bool), ValueError, "shape"),
        (np.zeros(3, bool), ValueError, "at least one"),
    ]:
        with pytest.raises(err, match=msg):
            v.reset(options={"reset_mask": bad})
    with pytest.raises(ValueError, match="reset options"):
        v.reset(options={"bogus": 1})


def test_render_rgb_array():
    env = vl_gym.GalleryEnv(render_mode="rgb_array", gallery="paper")
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (288, 480, 3) and frame.dtype == np.uint8
    assert len(np.unique(frame.reshape(-1, 3), axis=0)) > 3  # walls, agents, links drawn
    v = vl_gym.GalleryVectorEnv(num_envs=2, render_mode="rgb_array")
    v.reset(seed=0)
    assert len(v.render()) == 2


def test_sb3_vec_env_contract():
    from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

    env = vl_gym.sb3.make_vec_env("vl_gym/Gallery-v0", 4, seed=3, env_kwargs={"max_episode_steps": 15})
    assert env.get_attr("render_mode") == [None] * 4
    assert env.env_is_wrapped(gym.Wrapper) == [False] * 4
    obs = env.reset()
    assert obs.shape == (4, env.observation_space.shape[0])
    # The same seed through seed() reproduces the first observation.
    env.seed(3)
    np.testing.assert_array_equal(env.reset(), obs)
    wrapped = VecNormalize(VecMonitor(env))
    wrapped.reset()
    saw_end = False
    for _ in range(20):
        obs, rew, done, infos = wrapped.step(np.zeros((4, 4), np.float32))
        assert rew.dtype == np.float32 and done.dtype == np.bool_
        for d, info in zip(done, infos):
            if d:
                saw_end = True
                assert "terminal_observation" in info and "TimeLimit.truncated" in info
                assert "episode" in info  # added by VecMonitor
    assert saw_end


def test_baselines_pass_the_paper_gallery():
    env = gym.make("vl_gym/Gallery-v0", gallery="paper")
    for planner in (PaperSchedule(env), GeometricPlanner(env)):
        r = rollout(env, planner, seed=0)
        assert r["success"] and r["collisions"] == 0, (type(planner).__name__, r)
    # PaperSchedule replays Eq. 15: 180 deg until 4 s, 60 deg from 10 s.
    r = rollout(env, PaperSchedule(env), seed=0)
    theta = np.degrees(r["theta"][:, 0])
    assert theta[30] == pytest.approx(180.0) and theta[110] == pytest.approx(60.0, abs=0.5)


def test_baselines_on_random_galleries():
    # GeometricPlanner reads only the look-ahead rays and does not steer round a pillar standing
    # in its way (it passes 0 to 0.4 of the pillars family's galleries): the mixture without it.
    env = vl_gym.GalleryEnv(gallery={"kind": "random", "families": {"pillars": 0.0}})
    geo, paper = GeometricPlanner(env), PaperSchedule(env)
    seeds = range(5000, 5030)
    geo_ok = np.mean([rollout(env, geo, seed=s)["success"] for s in seeds])
    paper_ok = np.mean([rollout(env, paper, seed=s)["success"] for s in seeds])
    assert geo_ok >= 0.9, geo_ok
    assert paper_ok < geo_ok


def test_baselines_predict_batches():
    v = vl_gym.GalleryVectorEnv(num_envs=3)
    obs, _ = v.reset(seed=0)
    act, state = GeometricPlanner(v).predict(obs)
    assert act.shape == (3, 4) and act.dtype == np.float32 and state is None
    single, _ = GeometricPlanner(v).predict(obs[0])
    np.testing.assert_array_equal(single, act[0])


def test_default_env_config_file_lists_the_defaults():
    from pathlib import Path

    path = Path(__file__).resolve().parents[2] / "configs" / "envs" / "default.toml"
    assert vl_gym.build_env_config(path) == vl_gym.build_env_config()


def test_edge_inputs_are_errors_not_crashes():
    with pytest.raises(ValueError, match="gallery.length_m"):
        vl_gym.GalleryEnv(gallery={"kind": "random", "length_m": [0.8, 0.9]})
    env = vl_gym.GalleryEnv(render_mode="rgb_array")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="length_m"):
        env.reset(options={"gallery": {"kind": "random", "length_m": [0.8, 0.9]}})
    with pytest.raises(ValueError, match="width"):
        env.core.render(100_000, 100_000, 4.0)
    with pytest.raises(ValueError, match="span_m"):
        env.core.render(64, 64, 1e-9)
    # Geometry is bounded (the grids behind the queries grow with it) with an error naming the
    # key and the limit; within the bound a 10 km diagonal builds (the index coarsens).
    far = {"walls": [{"points": [[-1, 0], [1e4, 1e4]], "solid": "left"}], "centerline": [[0, 0], [1e4, 1e4 - 1]]}
    vl_gym.GalleryEnv(gallery=far).reset(seed=0)
    with pytest.raises(ValueError, match=r"gallery.centerline: coordinates must lie within ±10000 m"):
        vl_gym.GalleryEnv(gallery={"kind": "walls", "walls": [], "centerline": [[-1, 0], [1e12, 0]]})
    with pytest.raises(ValueError, match=r"gallery.walls\[0\]: coordinates"):
        vl_gym.GalleryEnv(gallery={**far, "walls": [{"points": [[-1e30, 1], [1e30, 1]], "solid": "left"}]})


def test_random_gallery_option_draws_from_the_env_rng():
    env = vl_gym.GalleryEnv(gallery="paper")
    env.reset(seed=3, options={"gallery": "random"})
    a = env.course["walls"]
    env.reset(options={"gallery": "random"})
    assert env.course["walls"] != a
    env.reset(seed=3, options={"gallery": "random"})
    assert env.course["walls"] == a
    # The same as a configured random gallery with that seed.
    ref = vl_gym.GalleryEnv()
    ref.reset(seed=3)
    assert ref.course["walls"] == a


def test_first_reset_with_a_mask_then_step():
    # A first reset with a full mask is a full reset: the same as one without a mask.
    v = vl_gym.GalleryVectorEnv(num_envs=2, autoreset_mode="disabled")
    obs, info = v.reset(seed=0, options={"reset_mask": np.array([True, True])})
    ref = vl_gym.GalleryVectorEnv(num_envs=2, autoreset_mode="disabled")
    ref_obs, _ = ref.reset(seed=0)
    np.testing.assert_array_equal(obs, ref_obs)
    assert info["_success"].all()
    a = np.full((2, 4), 0.5, np.float32)
    np.testing.assert_array_equal(v.step(a)[0], ref.step(a)[0])


def test_spec_is_the_interface():
    cfg = vl_gym.build_env_config(linkage="3link", sensing={"stations_m": [-0.2, 0.5, 1.5], "max_range_m": 2.5})
    spec = vl_gym.env_spec(cfg)
    env = vl_gym.GalleryEnv(cfg)
    obs, info = env.reset(seed=0)
    assert len(spec["observation"]) == obs.shape[0] == env.observation_space.shape[0]
    assert [v["station_m"] for v in spec["observation"] if v["name"] == "wall_right"] == [-0.2, 0.5, 1.5]
    np.testing.assert_array_equal(
        env.observation_space.high, np.array([v["high"] for v in spec["observation"]], np.float32)
    )
    assert [v["label"] for v in spec["action"]] == [
        "speed",
        "lateral",
        "heading_rate",
        "joint_rate[0]",
        "joint_rate[1]",
    ]
    assert spec["action"][2]["high"] == pytest.approx(np.radians(45.0))
    # The spec's entries, and is_success beside success (SB3's name for it).
    assert [k for k, *_ in spec["info"]] == vl_gym.INFO_KEYS == [k for k in info if k != "is_success"]
    assert info["is_success"] is info["success"] is False
    types = {k: d for k, d, *_ in spec["info"]}
    assert {k for k, v in info.items() if isinstance(v, bool)} == {k for k, d in types.items() if d == "bool"} | {
        "is_success"
    }
    v = vl_gym.GalleryVectorEnv(2, config=cfg)
    _, vinfo = v.reset(seed=0)
    assert all(vinfo[k].dtype == np.dtype(d) for k, d in types.items())
    assert spec["env_step_s"] == pytest.approx(0.1) and spec["n_joints"] == 2


def test_config_errors_carry_the_key():
    for make in (
        lambda: vl_gym.GalleryEnv(limits={"max_speed_mps": -1.0}),
        lambda: vl_gym.GalleryVectorEnv(2, limits={"max_speed_mps": -1.0}),
    ):
        with pytest.raises(vl_gym.ConfigError) as e:
            make()
        assert e.value.key == "limits.max_speed_mps" and isinstance(e.value, ValueError)
    with pytest.raises(vl_gym.ConfigError) as e:
        vl_gym.GalleryEnv(sensing={"rays": 3})
    assert e.value.key == "sensing.rays"
    env = vl_gym.GalleryEnv()
    with pytest.raises(vl_gym.ConfigError) as e:
        env.reset(seed=0, options={"gallery": {"kind": "random", "difficulty": 3}})
    assert e.value.key == "gallery.difficulty"
    with pytest.raises(vl_gym.ConfigError) as e:
        vl_gym.GalleryEnv(linkage="4link")
    assert e.value.key == "linkage"


def test_stepping_without_a_reset_raises_reset_needed():
    from gymnasium.error import ResetNeeded

    env = vl_gym.GalleryEnv(gallery="paper", max_episode_steps=1)
    a = np.zeros(4, np.float32)
    with pytest.raises(ResetNeeded):
        env.step(a)
    env.reset(seed=0)
    assert env.step(a)[3]
    with pytest.raises(ResetNeeded, match="call reset"):
        env.step(a)
    v = vl_gym.GalleryVectorEnv(2, autoreset_mode="disabled", max_episode_steps=1)
    with pytest.raises(ResetNeeded):
        v.step(np.zeros((2, 4), np.float32))
    v.reset(seed=0)
    v.step(np.zeros((2, 4), np.float32))
    with pytest.raises(ResetNeeded, match="reset_mask"):
        v.step(np.zeros((2, 4), np.float32))


def test_numpy_reference_reproduces_the_core():
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benches"))
    import numpy_reference

    assert numpy_reference.check_against_core(steps=15, num_envs=4) <= 1e-9


def test_suite_galleries_select_by_name():
    names = vl_gym.suite_galleries()
    assert len(names) >= 24 and all(names.values())
    env = vl_gym.GalleryEnv(gallery="suite:early_neck")
    env.reset(seed=0)
    walls = env.course["walls"]
    v = vl_gym.GalleryVectorEnv(2)
    v.reset(seed=0, options={"gallery": "suite:early_neck"})
    assert v.course(1)["walls"] == walls
    with pytest.raises(vl_gym.ConfigError, match="no suite gallery 'nope'"):
        vl_gym.GalleryEnv(gallery="suite:nope")


# CentreLinePlanner, a heuristic, collides with the pillar standing on the centre line of
# pillar_centre (a way either side of it); the oracle passes it.
KNOWN_FAILURES = {"CentreLinePlanner": ["pillar_centre"], "OraclePlanner": []}


@pytest.mark.parametrize("planner", ["CentreLinePlanner", "OraclePlanner"])
def test_the_map_planners_pass_the_whole_suite(planner):
    from vl_gym import baselines

    failed = []
    for name in vl_gym.suite_galleries():
        env = vl_gym.GalleryEnv(gallery=f"suite:{name}")
        out = rollout(env, getattr(baselines, planner)(env), seed=0)
        if not out["success"]:
            failed.append(name)
    assert failed == KNOWN_FAILURES[planner]


def test_corridor_profile():
    env = vl_gym.GalleryEnv(gallery="paper")
    env.reset(seed=0)
    c = env.core.corridor(0.1)
    # The paper's gallery: 1.2 m wide, 0.6 m in the constriction (centre line from x = -0.5).
    k_open, k_neck = int(round(1.0 / 0.1)), int(round(3.0 / 0.1))
    assert abs(c["lo"][k_open] + 0.6) < 0.03 and abs(c["hi"][k_open] - 0.6) < 0.03
    assert abs(c["hi"][k_neck] - c["lo"][k_neck] - 0.6) < 0.03


def test_reset_does_not_depend_on_history():
    # Gymnasium's partial-reset contract: rows reset with a seed start as a fresh reset with it.
    v = vl_gym.GalleryVectorEnv(3, autoreset_mode="disabled")
    first, _ = v.reset(seed=[0, 1, 2])
    for _ in range(5):
        v.step(np.full((3, 4), 0.3, np.float32))
    again, info = v.reset(seed=[0, 1, 0], options={"reset_mask": np.array([True, True, False])})
    np.testing.assert_array_equal(again[:2], first[:2])
    env = vl_gym.GalleryEnv(start_noise_m=0.02)
    a, ia = env.reset(seed=4)
    env.step(np.ones(4, np.float32))
    b, ib = env.reset(seed=4)
    np.testing.assert_array_equal(a, b)
    assert ia["tracking_error"] == ib["tracking_error"] > 0.0


@pytest.mark.parametrize("mode", [AutoresetMode.SAME_STEP, AutoresetMode.NEXT_STEP, AutoresetMode.DISABLED])
def test_matches_sync_vector_env_step_for_step(mode):
    """SyncVectorEnv over single envs is the oracle: same seeds, same random actions, episodes
    ending at different times (collisions at difficulty 1); every output and info entry equal,
    masked entries included. DISABLED resets the ended rows with a mask and new seeds."""
    from gymnasium.utils.env_checker import data_equivalence
    from gymnasium.vector import SyncVectorEnv

    n = 4
    ours = vl_gym.GalleryVectorEnv(n, autoreset_mode=mode, difficulty=1.0)
    sync = SyncVectorEnv([lambda: vl_gym.GalleryEnv(difficulty=1.0) for _ in range(n)], autoreset_mode=mode)
    assert data_equivalence(ours.reset(seed=[3, 4, 5, 6]), sync.reset(seed=[3, 4, 5, 6]))
    rng = np.random.default_rng(0)
    ended = set()
    for t in range(120):
        act = rng.uniform(-1, 1, (n, 4)).astype(np.float32)
        act[:, 0] = 1.0  # full speed: walls come soon
        a, b = ours.step(act), sync.step(act)
        assert data_equivalence(a, b), f"step {t}"
        done = a[2] | a[3]
        ended |= {(t, i) for i in np.flatnonzero(done)}
        if mode == AutoresetMode.DISABLED and done.any():
            seeds = [int(rng.integers(1000)) for _ in range(n)]
            opts = lambda: {"reset_mask": done.copy()}  # noqa: E731 - each env pops its own copy
            assert data_equivalence(ours.reset(seed=seeds, options=opts()), sync.reset(seed=seeds, options=opts()))
    assert len({t for t, _ in ended}) >= 3, f"episodes must end at different times: {sorted(ended)}"


def test_vector_env_errors_read_as_gymnasiums():
    v = vl_gym.GalleryVectorEnv(3)
    v.reset(seed=0)
    with pytest.raises(TypeError):
        v.step(0)
    with pytest.raises(ValueError, match=r"`options\['reset_mask'\]` must have shape `\(3,\)`, got \(1,\)"):
        v.reset(options={"reset_mask": np.array([True])})
    with pytest.raises(TypeError, match="must have `dtype=np.bool_`"):
        v.reset(options={"reset_mask": np.array([1, 0, 0])})
    with pytest.raises(TypeError, match="must be a numpy array"):
        v.reset(options={"reset_mask": [True, False, True]})
    with pytest.raises(ValueError, match="at least one True value"):
        v.reset(options={"reset_mask": np.zeros(3, bool)})


def test_sb3_infos_carry_time_limit_truncated_every_step():
    env = vl_gym.sb3.make_vec_env("vl_gym/Gallery-v0", 3, seed=0, env_kwargs={"max_episode_steps": 4})
    env.reset()
    for t in range(5):
        _, _, dones, infos = env.step(np.zeros((3, 4), np.float32))
        assert all(set(i) >= {"TimeLimit.truncated"} for i in infos)
        assert [i["TimeLimit.truncated"] for i in infos] == [t == 3] * 3, t


def test_seeds_and_thread_counts_are_checked_before_any_work():
    v = vl_gym.GalleryVectorEnv(2)
    for bad in (1.5, -1, 2**64 - 1, [0, 1.5], [0, -3], "7", True):
        with pytest.raises(ValueError, match="seed"):
            v.reset(seed=bad)
    obs, _ = v.reset(seed=[2**64 - 1, None])  # the largest seed is fine
    assert obs.shape == (2, v.single_observation_space.shape[0])
    sb3 = vl_gym.sb3.make_vec_env("vl_gym/Gallery-v0", 2)
    with pytest.raises(ValueError, match="seed"):  # refused when given, not at the next reset
        sb3.seed(1.5)
    with pytest.raises(ValueError, match=r"seed\[1\]"):
        sb3.seed([0, 1.5])
    sb3.reset()
    for threads in ("2", -1, 1.0):
        with pytest.raises(ValueError, match="num_threads"):
            vl_gym.GalleryVectorEnv(2, num_threads=threads)


@pytest.mark.parametrize(
    "kwargs, key",
    [
        ({"dt": float("nan")}, "dt"),
        ({"limits": {"max_speed_mps": float("inf")}}, "limits.max_speed_mps"),
        ({"sensing": {"stations_m": [0.0, float("nan")]}}, "sensing.stations_m[1]"),
        ({"gallery": {"kind": "walls", "centerline": [[0, 0], [math.inf, 0]]}}, "gallery.centerline[1][0]"),
    ],
)
def test_non_finite_config_values_name_their_key(kwargs, key):
    # JSON has no NaN: these read "invalid JSON: expected value at line 1 column 8" before.
    with pytest.raises(vl_gym.ConfigError) as e:
        vl_gym.GalleryEnv(**kwargs)
    assert e.value.key == key and "finite" in str(e.value), str(e.value)
    env = vl_gym.GalleryEnv()
    with pytest.raises(vl_gym.ConfigError) as e:
        env.reset(seed=0, options={"gallery": {"kind": "random", "difficulty": float("nan")}})
    assert e.value.key == "gallery.difficulty"


def test_unknown_reset_options_are_errors_in_every_facade():
    env = vl_gym.GalleryEnv()
    env.reset(seed=0)
    before = env.state
    with pytest.raises(ValueError, match=r"unknown reset options \['galery'\]"):
        env.reset(seed=1, options={"galery": "paper"})
    np.testing.assert_array_equal(env.state["positions"], before["positions"])
    venv = vl_gym.sb3.make_vec_env("vl_gym/Gallery-v0", n_envs=2, seed=0)
    with pytest.raises(ValueError, match=r"unknown reset options \['galery'\]"):
        venv.set_options({"galery": "paper"})
    with pytest.raises(ValueError, match="unknown reset options"):
        venv.set_options([{"gallery": "paper"}, {"seed": 3}])
    venv.set_options({"gallery": "paper"})
    venv.reset()
    assert venv.course(1)["exit_s"] == 4.4


def test_a_finite_float64_action_beyond_float32_is_clipped_not_inf():
    # 1e300 used to be cast to float32 first and refused as "inf".
    env, ref = vl_gym.GalleryEnv(), vl_gym.GalleryEnv()
    env.reset(seed=0)
    ref.reset(seed=0)
    a = env.step(np.array([1e300, -1e300, 0.5, 2.0]))
    b = ref.step(np.array([1.0, -1.0, 0.5, 1.0], np.float32))
    np.testing.assert_array_equal(a[0], b[0])
    assert a[1] == b[1]


@pytest.mark.parametrize("num_envs", [4, 32])  # 16 and 128 entries: both ways of checking float32 actions
def test_float32_batches_are_checked_and_clipped_by_size(num_envs):
    env, ref = vl_gym.GalleryVectorEnv(num_envs), vl_gym.GalleryVectorEnv(num_envs)
    env.reset(seed=0)
    ref.reset(seed=0)
    a = np.random.default_rng(0).uniform(-3, 3, (num_envs, 4)).astype(np.float32)
    bad = a.copy()
    bad[num_envs - 1, 2] = np.nan
    with pytest.raises(ValueError, match=rf"action\[{num_envs - 1}, 2\] is nan: actions must be finite"):
        env.step(bad)
    out, want = env.step(a), ref.step(np.clip(a, -1, 1))
    np.testing.assert_array_equal(out[0], want[0])
    np.testing.assert_array_equal(out[1], want[1])


def test_max_episode_steps_reaches_the_core_through_each_maker():
    # gym.make consumes max_episode_steps for its TimeLimit (the env never sees it), so the
    # env's own limit is set as a config key; make_vec passes it to the vector entry point.
    stop = np.array([-1, 0, 0, 0], np.float32)
    for env in (
        vl_gym.GalleryEnv(max_episode_steps=50),
        gym.make("vl_gym/Gallery-v0", config={"max_episode_steps": 50}),
    ):
        env.reset(seed=0)
        assert [env.step(stop)[3] for _ in range(50)] == [False] * 49 + [True]
    v = gym.make_vec("vl_gym/Gallery-v0", num_envs=2, vectorization_mode="vector_entry_point", max_episode_steps=50)
    v.reset(seed=0)
    assert [bool(v.step(np.stack([stop, stop]))[3].all()) for _ in range(50)] == [False] * 49 + [True]


def test_refused_resets_reseed_nothing_and_huge_integers_name_their_key():
    env = vl_gym.GalleryEnv()
    env.reset(seed=0)
    state = copy.deepcopy(env.np_random.bit_generator.state)
    for seed, options in ((1, {"gallery": {"kind": "random", "difficulty": 3}}), (2**64, None), (True, None)):
        with pytest.raises(ValueError):
            env.reset(seed=seed, options=options)
    assert env.np_random.bit_generator.state == state
    with pytest.raises(vl_gym.ConfigError) as e:
        vl_gym.GalleryEnv(dt=10**400)  # JSON readers take numbers as float64: "invalid JSON" with no key
    assert e.value.key == "dt"


@pytest.mark.parametrize("sweep", [0.0, 0.02])
def test_a_thin_wall_between_stations_is_read_only_by_a_swept_station(sweep):
    """A 2 cm blade from the left wall down to 0.2 m left of the heading line, halfway between
    the stations at 0.3 and 0.6 m ahead: the point readings see the corridor's 0.6 m either side;
    with `sweep_m`, the station at 0.3 m reads the blade's edge on its left and nothing else moves."""
    start = 0.5  # the formation's tip starts on the centre line at x = 0.5 m, heading along +x
    blade = start + 0.45
    walls = [
        {
            "points": [
                [0, 0.6],
                [blade - 0.01, 0.6],
                [blade - 0.01, 0.2],
                [blade + 0.01, 0.2],
                [blade + 0.01, 0.6],
                [6, 0.6],
            ],
            "solid": "left",
        },
        {"points": [[0, -0.6], [6, -0.6]], "solid": "right"},
    ]
    gallery = {"kind": "walls", "walls": walls, "centerline": [[0, 0], [6, 0]]}
    sensing = {"stations_m": [-0.4, 0.0, 0.3, 0.6, 0.9], "max_range_m": 2.0, "sweep_m": sweep}
    env = vl_gym.GalleryEnv(gallery=gallery, sensing=sensing, start_noise_m=0.0)
    obs, _ = env.reset(seed=0)
    read = {name.split(":")[0]: v for name, v in zip(env.observation_names, obs)}
    left = [read[f"wall_left@{s:+.2f}m"] for s in sensing["stations_m"]]
    right = [read[f"wall_right@{s:+.2f}m"] for s in sensing["stations_m"]]
    tip_y = float(read["lateral"])
    assert right == pytest.approx([0.6 + tip_y] * 5, abs=1e-5)
    want = [0.6 - tip_y] * 5
    if sweep:
        want[2] = 0.2 - tip_y
    assert left == pytest.approx(want, abs=1e-5), (left, env.observation_names)
    assert "sweep_m" not in vl_gym.build_env_config()["sensing"]  # configs without it are unchanged


def test_a_sweep_too_fine_for_its_stations_is_refused_by_name():
    with pytest.raises(
        vl_gym.ConfigError, match=r"sensing\.sweep_m: takes 2001 cross-lines across the stations, at most 1024"
    ):
        vl_gym.GalleryEnv(sensing={"stations_m": [-0.4, 1.6], "sweep_m": 0.001})
    with pytest.raises(vl_gym.ConfigError, match=r"sensing\.sweep_m: must be"):
        vl_gym.GalleryEnv(sensing={"sweep_m": -0.1})
