"""Gymnasium's and SB3's conventions the envs follow (success, frame rate and size, human rendering,
time limits, SB3's make_vec_env), and the facade's arguments refused by name."""

import json
import pickle
import tracemalloc
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import vl_gym
import vl_gym.sb3
from vl_gym import ConfigError
from vl_gym.baselines import PaperSchedule
from vl_gym.envs import HUMAN_TILES, tile

ID = "vl_gym/Gallery-v0"
STOP = np.array([-1, 0, 0, 0], np.float32)


def test_is_success_sits_beside_success_in_every_env():
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import DummyVecEnv

    # A flown episode that succeeds: is_success is True where success is, in the info SB3 reads.
    venv = DummyVecEnv([lambda: Monitor(gym.make(ID, gallery="paper"))])
    env = venv.envs[0].unwrapped
    planner = PaperSchedule(env)
    obs = venv.reset()
    for _ in range(1000):
        obs, _, dones, infos = venv.step(planner.predict(obs)[0])
        if dones[0]:
            break
    assert dones[0] and infos[0]["success"] is True and infos[0]["is_success"] is True
    assert "episode" in infos[0]  # Monitor's, which SB3 logs with the success rate
    # One that does not: False, under both names.
    env = gym.make(ID, gallery="paper", max_episode_steps=2)
    env.reset(seed=0)
    info = [env.step(STOP)[4] for _ in range(2)][-1]
    assert info["is_success"] is info["success"] is False
    # The vector env: an array and its mask, in final_info too.
    v = vl_gym.GalleryVectorEnv(3, gallery="paper", max_episode_steps=2, autoreset_mode=AutoresetMode.SAME_STEP)
    _, info = v.reset(seed=0)
    assert info["is_success"].dtype == np.bool_ and info["_is_success"].all()
    v.step(np.stack([STOP] * 3))
    _, _, _, trunc, info = v.step(np.stack([STOP] * 3))
    assert trunc.all() and (info["final_info"]["is_success"] == info["final_info"]["success"]).all()


def test_render_fps_is_the_env_step_and_frames_take_their_size():
    for frame_skip, fps in ((10, 10.0), (4, 25.0), (1, 100.0)):
        env = vl_gym.GalleryEnv(frame_skip=frame_skip, render_mode="rgb_array", render_width=64, render_height=40)
        assert env.metadata["render_fps"] == pytest.approx(fps)
        env.reset(seed=0)
        assert env.render().shape == (40, 64, 3)
        assert gym.make(ID, frame_skip=frame_skip).metadata["render_fps"] == pytest.approx(fps)
        v = vl_gym.GalleryVectorEnv(2, frame_skip=frame_skip, render_mode="rgb_array", render_height=30)
        v.reset(seed=0)
        assert v.metadata["render_fps"] == pytest.approx(fps) and v.render()[1].shape == (30, 480, 3)
        s = vl_gym.sb3.make_vec_env(
            ID, 2, env_kwargs={"frame_skip": frame_skip, "render_mode": "rgb_array", "render_width": 50}
        )
        s.reset()
        assert s.metadata["render_fps"] == pytest.approx(fps) and s.get_images()[0].shape == (288, 50, 3)
    assert vl_gym.GalleryEnv.metadata["render_fps"] == 10  # the class's, what registration checks, is kept
    clone = pickle.loads(pickle.dumps(env))
    clone.reset(seed=0)
    assert clone.render().shape == (40, 64, 3)
    for kwargs in ({"render_width": -1}, {"render_height": 2.5}, {"render_width": 0}, {"render_height": 5000}):
        (key,) = kwargs
        for make in (vl_gym.GalleryEnv, lambda **k: vl_gym.GalleryVectorEnv(2, **k)):
            with pytest.raises(ConfigError, match=rf"{key}: must be a whole number of pixels in \[1, 4096\]") as e:
                make(render_mode="rgb_array", **kwargs)
            assert e.value.key == key


def test_the_vector_env_renders_human_as_a_grid_of_its_first_sub_envs():
    matplotlib = pytest.importorskip("matplotlib")
    matplotlib.use("Agg")
    warnings.simplefilter("ignore", UserWarning)  # Agg cannot show a window; the image is drawn all the same
    n = HUMAN_TILES + 2
    human = gym.make_vec(ID, num_envs=n, vectorization_mode="vector_entry_point", render_mode="human")
    twin = vl_gym.GalleryVectorEnv(n, render_mode="rgb_array")
    assert human.render_mode == "human" and "human" in human.metadata["render_modes"]
    for step in range(2):
        if step == 0:
            human.reset(seed=3), twin.reset(seed=3)
        else:
            a = np.zeros((n, 4), np.float32)
            human.step(a), twin.step(a)
        want = tile(list(twin.render()[:HUMAN_TILES]))
        assert want.shape == (4 * 288, 4 * 480, 3)
        np.testing.assert_array_equal(human.unwrapped.shown_frame, want)
        shown = matplotlib.pyplot.gcf().axes[0].images[0].get_array()  # what the window holds
        np.testing.assert_array_equal(np.asarray(shown), want)
    assert human.render() is None
    human.close()
    assert not matplotlib.pyplot.get_fignums()


@pytest.mark.parametrize("n", [5, 1000])
def test_gym_make_max_episode_steps_gives_episodes_of_n_steps(n):
    # The paper's gallery gives the env a limit of its own of 390 steps (10 s per metre).
    for env in (gym.make(ID, gallery="paper", max_episode_steps=n), gym.make(gym.make(ID, max_episode_steps=n).spec)):
        env.reset(seed=0)
        truncated = [env.step(STOP)[3] for _ in range(n)]
        assert truncated == [False] * (n - 1) + [True]
        assert env.unwrapped.config["max_episode_steps"] == n == env.spec.max_episode_steps
    for env in (gym.make(ID, gallery="paper"), gym.make(ID, gallery="paper", max_episode_steps=-1)):
        env.reset(seed=0)
        assert next(i for i in range(1, 2000) if env.step(STOP)[3]) == 390


def test_make_vec_env_takes_sb3s_arguments_and_refuses_the_old_call_by_name():
    import inspect

    from stable_baselines3.common.env_util import make_vec_env as sb3_make_vec_env

    ours, theirs = inspect.signature(vl_gym.sb3.make_vec_env), inspect.signature(sb3_make_vec_env)
    assert list(ours.parameters)[: len(theirs.parameters)] == list(theirs.parameters)
    env = vl_gym.sb3.make_vec_env("vl_gym/Gallery3Link-v0", n_envs=3, seed=7, start_index=2)
    assert env.num_envs == 3 and env.action_space.shape == (5,)  # the id's registered linkage
    again = vl_gym.sb3.make_vec_env(ID, 3, seed=9, env_kwargs={"linkage": "3link"}, vec_env_kwargs={"num_threads": 1})
    np.testing.assert_array_equal(env.reset(), again.reset())  # seed + start_index + i
    with pytest.raises(ConfigError) as e:
        vl_gym.sb3.make_vec_env(4, seed=0, max_episode_steps=15, num_threads=2)
    assert e.value.key == "env_id"
    assert str(e.value).endswith(
        "here make_vec_env('vl_gym/Gallery-v0', n_envs=4, seed=0, env_kwargs={'max_episode_steps': 15}, "
        "vec_env_kwargs={'num_threads': 2})"
    )
    with pytest.raises(ConfigError, match="^num_envs: make_vec_env takes SB3's arguments"):
        vl_gym.sb3.make_vec_env(num_envs=2)
    for kwargs, key in (
        ({"env_id": "CartPole-v1"}, "env_id"),
        ({"monitor_dir": "logs"}, "monitor_dir"),
        ({"vec_env_cls": object}, "vec_env_cls"),
        ({"vec_env_kwargs": {"copy": False}}, "vec_env_kwargs"),
        ({"env_kwargs": 5}, "env_kwargs"),
        ({"start_index": -1}, "start_index"),
    ):
        with pytest.raises(ConfigError) as e:
            vl_gym.sb3.make_vec_env(**{"env_id": ID, **kwargs})
        assert e.value.key == key, e.value


def test_a_batch_past_the_budget_is_refused_by_num_envs_before_any_per_env_allocation():
    with pytest.raises(ConfigError, match=r"^num_envs: would allocate about .* for 100000000 envs") as e:
        vl_gym.sb3.make_vec_env(ID, 10**8)
    assert e.value.key == "num_envs"
    # A million envs past a 1 MB budget: refused before a list per env (64 MB of dicts before).
    tracemalloc.start()
    with pytest.raises(ConfigError, match="num_envs"):
        vl_gym.sb3.GallerySB3VecEnv(10**6, memory_budget_mb=1.0)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert peak < 4 * 2**20, peak


def test_facade_arguments_of_the_wrong_kind_are_refused_by_name(tmp_path):
    sb3 = vl_gym.sb3.make_vec_env(ID, 2)
    cases = [
        (lambda: vl_gym.GalleryEnv(linkage=5), "linkage", "must be one of ['2link', '3link'] or a dict, not int (5)"),
        (lambda: vl_gym.GalleryEnv(linkage=[1]), "linkage", "not list"),
        (lambda: vl_gym.GalleryEnv(render_mode=5), "render_mode", "must be one of"),
        (lambda: vl_gym.GalleryEnv().half_span("a"), "theta", "must be a number (rad)"),
        (lambda: vl_gym.GalleryVectorEnv(2, copy="no"), "copy", "must be True or False"),
        (lambda: vl_gym.GalleryVectorEnv(2, autoreset_mode=3), "autoreset_mode", "must be an AutoresetMode"),
        (lambda: sb3.course("a"), "index", "must be an integer in [0, 1]"),
        (lambda: sb3.state(9), "index", "must be an integer in [0, 1], got 9"),
        (lambda: sb3.get_attr("num_envs", indices="a"), "indices", "must be None, an index or a list"),
        (lambda: sb3.seed("a"), "seed", "must be None, an integer or a list"),
        (lambda: sb3.set_options([{"gallery": "paper"}, {"gallery": "random"}]), 'options["gallery"]', "env 1's"),
        (lambda: sb3.set_options([{}]), "options", "list has 1 entries, expected num_envs=2"),
        (lambda: vl_gym.memory_estimate({}, "a"), "num_envs", "must be an integer"),
        (lambda: vl_gym.OnnxPolicy(5), "path", "must be a path to an ONNX file"),
    ]
    for call, key, words in cases:
        with pytest.raises(ConfigError) as e:
            call()
        assert e.value.key == key and words in str(e.value), (key, str(e.value))
    assert sb3.reset().shape[0] == 2  # refused options left nothing behind


def test_non_finite_scenario_values_are_named_by_key_before_the_core(tmp_path):
    base = vl_gym.load_scenario("gallery_2link")
    nested = json.loads(json.dumps(base))
    nested["controller"]["kp"] = float("inf")
    listed = json.loads(json.dumps(base))
    listed["linkage"]["links"][1]["spacing_m"] = float("-inf")
    file = tmp_path / "bad.json"
    file.write_text(json.dumps({**base, "dt": float("nan")}))  # Python writes NaN, which JSON lacks
    for config, key in (
        ({**base, "dt": float("nan")}, "dt"),
        (nested, "controller.kp"),
        (listed, "linkage.links[1].spacing_m"),
        (str(file), "dt"),
    ):
        for run in (vl_gym.load_scenario, vl_gym.run_scenario):
            with pytest.raises(ConfigError, match="must be a finite number") as e:
                run(config)
            assert e.value.key == key
