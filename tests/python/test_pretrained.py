"""The shipped pretrained policy: it loads without training, is the run its provenance names, and
still scores its recorded suite figure on today's env (a change of the env that breaks it fails)."""

import json

import numpy as np
import pytest

import vl_gym
from vl_gym import ConfigError, cli
from vl_gym.lab.evaluate import LearnedPolicy, model_file, suite_successes
from vl_gym.policy import pretrained_dir, rust_flight


def test_the_pretrained_policy_still_passes_its_recorded_suite():
    policy = vl_gym.load_pretrained()
    passed = suite_successes(policy, policy.env_config)
    failed = [n for n, ok in passed.items() if not ok]
    assert sum(passed.values()) >= policy.provenance["onnx_suite_successes"], failed


def test_the_pretrained_graph_is_the_shipped_model():
    policy = vl_gym.load_pretrained()
    train = policy.provenance["train_config"]
    built = vl_gym.build_env_config(None, **train["env"])
    if "pillars" not in policy.env_config["gallery"]["families"]:
        # Shipped before the pillars family joined the default mixture: its config has no key for it.
        del built["gallery"]["families"]["pillars"]
    assert policy.env_config == built
    sb3 = LearnedPolicy("pretrained")
    assert sb3.train_config.seed == train["seed"] == policy.provenance["seed"]
    obs = np.random.default_rng(0).normal(size=(256, sb3.model.observation_space.shape[0])).astype(np.float32)
    np.testing.assert_allclose(policy.predict(obs)[0], sb3.predict(obs)[0], rtol=0, atol=1e-5)


def test_an_unknown_pretrained_name_lists_the_shipped_ones():
    assert model_file("pretrained") == model_file("pretrained:dagger_gallery")
    assert model_file("pretrained").is_file()
    with pytest.raises(ConfigError, match="no pretrained policy 'nope'; shipped: dagger_gallery"):
        vl_gym.load_pretrained("nope")


def test_vl_gym_evaluate_takes_the_pretrained_policy(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # its report goes to ./runs/pretrained/, not into the package
    assert cli.main(["evaluate", "--model", "pretrained", "--n-galleries", "1", "--difficulties", "0"]) == 0
    result = json.loads((tmp_path / "runs" / "pretrained" / "evaluation.json").read_text())
    # The suite has grown since the policy was shipped (the pillar galleries): it passes at
    # least the galleries it passed then.
    passed = round(result["suite"]["learned"] * len(vl_gym.suite_galleries()))
    assert passed >= vl_gym.load_pretrained().provenance["onnx_suite_successes"]


@pytest.mark.parametrize("load", [vl_gym.load_pretrained, lambda: LearnedPolicy("pretrained")])
def test_a_policy_in_another_env_says_which_env_it_needs_and_builds_it(load):
    import gymnasium as gym

    policy = load()
    obs, _ = gym.make("vl_gym/Gallery-v0", gallery="paper").reset(seed=0)  # the default env: 8 stations
    assert obs.shape[0] != policy.observation_dim
    for bad in (obs, np.stack([obs, obs]), np.zeros((2, 2, policy.observation_dim))):
        with pytest.raises(ValueError) as e:
            policy.predict(bad)
        message = str(e.value)
        assert "this policy reads observations of 40 entries" in message
        assert "differs from the defaults in sensing.stations_m" in message
        assert "pol.make_env(gallery='paper')" in message and "config=pol.env_config" in message
    assert "has 30 entries" in str(pytest.raises(ValueError, policy.predict, obs).value)
    # Both ways the message shows build the env it was trained for, and the policy flies it.
    made = gym.make("vl_gym/Gallery-v0", config=policy.env_config, gallery="paper")
    for env in (policy.make_env(gallery="paper"), made):
        obs, _ = env.reset(seed=0)
        assert env.unwrapped.config == {**policy.env_config, "gallery": {"kind": "paper"}}
        action, _ = policy.predict(obs)
        assert env.action_space.contains(action)
        assert policy.predict(np.stack([obs, obs]))[0].shape == (2, *env.action_space.shape)
    # make_env takes gym.make's arguments too, and refuses a bad key by name.
    env = policy.make_env(gallery="paper", render_mode="rgb_array", max_episode_steps=5)
    assert env.render_mode == "rgb_array" and env.spec.max_episode_steps == 5
    with pytest.raises(ConfigError, match="difficulty"):
        policy.make_env(gallery="paper", difficulty=0.5)


@pytest.mark.parametrize("gallery", ["paper", "suite:offset_neck_up_far"])
def test_an_episode_flown_in_rust_is_the_env_flown_by_the_same_policy(gallery):
    """The Rust runtime flying the Rust env, against the Python env stepped with its actions
    and ONNX Runtime asked in every state it visits."""
    policy = vl_gym.load_pretrained()
    cfg = vl_gym.build_env_config(policy.env_config, gallery=gallery)
    flight = rust_flight(pretrained_dir() / "policy.onnx", cfg, seed=3)
    env = vl_gym.GalleryEnv(config=cfg)
    obs, _ = env.reset(seed=3)
    ended = False
    for t, action in enumerate(flight["actions"]):
        assert not ended and np.array_equal(obs, flight["obs"][t]), t
        np.testing.assert_allclose(policy.predict(obs)[0], action, rtol=0, atol=1e-5)
        obs, _, terminated, truncated, _ = env.step(action)
        ended = terminated or truncated
    assert ended and terminated == flight["terminated"] and np.array_equal(obs, flight["obs"][-1])
    assert len(flight["actions"]) > 50


def test_the_learned_scenario_is_the_env_flown_by_the_same_policy():
    """`[schedule] kind = "policy"`: the scenario runner's run of the shipped policy on the paper's
    gallery, sample by sample, against the Python env of the config it flew, stepped with the
    actions the same graph takes in Rust."""
    tr = vl_gym.run_scenario("gallery_learned")
    cfg = tr.env_config
    assert (
        cfg["gallery"] == {"kind": "paper"}
        and cfg["disturbances"] == vl_gym.load_scenario("gallery_2link")["disturbances"]
    )
    flight = rust_flight(pretrained_dir() / "policy.onnx", cfg, seed=tr.config["seed"])
    assert len(tr.t) == len(flight["actions"]) + 1
    env = vl_gym.GalleryEnv(config=cfg)
    env.reset(seed=tr.config["seed"])
    for t, action in enumerate(flight["actions"]):
        env.step(action)
        state = env.state
        assert np.array_equal(state["positions"], tr.positions[t + 1]), t
        assert np.array_equal(state["theta"], tr.theta_desired[t + 1]), t
    # The run ends where every agent is past the exit, without a collision.
    assert flight["terminated"] and tr.exit_time_s == pytest.approx(tr.t[-1])
    assert tr.past_exit[-1] == 9 and tr.past_exit[-2] < 9 and tr.metrics["wall_collisions"] == 0


def test_a_policy_scenario_resolves_its_model_and_names_it_when_missing(tmp_path):
    text = vl_gym.builtin_scenarios()["gallery_learned"]
    (tmp_path / "pol").mkdir()
    (tmp_path / "pol" / "p.onnx").write_bytes((pretrained_dir() / "policy.onnx").read_bytes())
    (tmp_path / "s.toml").write_text(text.replace('model = "pretrained"', 'model = "pol/p.onnx"'))
    tr = vl_gym.run_scenario(tmp_path / "s.toml")  # relative to the config's folder
    assert tr.exit_time_s == vl_gym.run_scenario("gallery_learned").exit_time_s
    (tmp_path / "m.toml").write_text(text.replace('model = "pretrained"', 'model = "missing.onnx"'))
    with pytest.raises(ConfigError, match="missing.onnx") as e:
        vl_gym.run_scenario(tmp_path / "m.toml")
    assert e.value.key == "schedule.model"
    (tmp_path / "j.toml").write_text(text.replace('model = "pretrained"', 'model = "s.toml"'))
    with pytest.raises(ConfigError, match="cannot read the ONNX graph") as e:
        vl_gym.run_scenario(tmp_path / "j.toml")
    assert e.value.key == "schedule.model"


def test_a_policy_scenario_whose_world_the_graph_cannot_read_names_the_model():
    cfg = vl_gym.load_scenario("gallery_learned")
    cfg["linkage"] = vl_gym.load_scenario("gallery_3link")["linkage"]  # one joint more to command
    with pytest.raises(ConfigError, match="the graph maps .* observations to 4 actions, the env .* to 5") as e:
        vl_gym.run_scenario(cfg)
    assert e.value.key == "schedule.model"
