"""vl-gym export: the ONNX graph acts as SB3's predict does, with the run's normalisation folded in
and its env config in the metadata."""

import json
from dataclasses import asdict

import numpy as np
import pytest

import vl_gym
from vl_gym import ConfigError, OnnxPolicy, cli
from vl_gym.lab.evaluate import LearnedPolicy
from vl_gym.lab.export import episode_observations, export
from vl_gym.lab.train import policy_kwargs
from vl_gym.lab.train_config import load_train_config
from vl_gym.policy import rust_actions


def saved_run(tmp_path, algo: str, policy: dict | None = None, **env) -> tuple:
    """A run folder as `vl-gym train` writes it: an untrained model (``policy``: its
    ``policy_kwargs``, else the config's) whose output layer is scaled up (so that actions reach
    the bounds) and VecNormalize statistics of real observations."""
    from stable_baselines3 import PPO, SAC
    from stable_baselines3.common.vec_env import VecNormalize

    from vl_gym.sb3 import make_vec_env

    base = "configs/train/dagger_gallery.toml" if algo == "ppo" else "configs/train/sac_gallery.toml"
    base_cfg = load_train_config(base)
    algo_kwargs = {**base_cfg.algo_kwargs, **({"policy_kwargs": policy} if policy is not None else {})}
    cfg = load_train_config(base, env={**base_cfg.env, **env}, algo_kwargs=algo_kwargs)
    (tmp_path / "config.json").write_text(json.dumps(asdict(cfg)))
    venv = VecNormalize(make_vec_env("vl_gym/Gallery-v0", 4, seed=0, env_kwargs=cfg.env))
    rng = np.random.default_rng(0)
    venv.reset()
    for _ in range(100):
        venv.step(rng.uniform(-1, 1, (4, venv.action_space.shape[0])).astype(np.float32))
    venv.save(str(tmp_path / "vecnormalize.pkl"))
    if algo == "ppo":
        model = PPO("MlpPolicy", venv, seed=0, device="cpu", policy_kwargs=policy_kwargs(cfg))
        model.policy.action_net.weight.data *= 300.0
    else:
        model = SAC("MlpPolicy", venv, seed=0, device="cpu", policy_kwargs={"net_arch": [64, 64]})
        model.policy.actor.mu.weight.data *= 30.0
    model.save(tmp_path / "model.zip")
    return tmp_path / "model.zip", cfg


MLP = {"net_arch": [64, 64]}
STATIONS = {"net_arch": [32], "features_extractor_class": "stations", "features_extractor_kwargs": {"hidden": 16}}


# The default run's network (a station network, then an MLP), an MLP alone, SAC's.
@pytest.mark.parametrize(
    ("algo", "policy", "env"),
    [("ppo", None, {}), ("ppo", MLP, {}), ("ppo", STATIONS, {"linkage": "3link"}), ("sac", None, {})],
    ids=str,
)
def test_the_graph_acts_as_sb3_predicts_on_real_episodes(tmp_path, algo, policy, env):
    model, cfg = saved_run(tmp_path, algo, policy, **env)
    report = export(model, tmp_path / "policy.onnx", check_observations=1024)
    assert report["checked"] == 1024 and report["max_abs_difference"] < 1e-5, report
    runner, policy = OnnxPolicy(tmp_path / "policy.onnx"), LearnedPolicy(model)
    assert runner.env_config == vl_gym.build_env_config(None, **cfg.env)
    # Other episodes than the export's own check, one observation at a time and as a batch.
    obs = episode_observations(policy, runner.env_config, 1200, num_envs=6, seed=11)
    ours, theirs = runner.predict(obs)[0], policy.predict(obs)[0]
    np.testing.assert_allclose(ours, theirs, rtol=0, atol=1e-5)
    assert np.array_equal(runner.predict(obs[7])[0], ours[7])
    # The core's reader of the graph, which flies it in the simulator, agrees with ONNX Runtime.
    rust = rust_actions(tmp_path / "policy.onnx", obs)
    np.testing.assert_allclose(rust, ours, rtol=0, atol=1e-5)
    space = policy.model.action_space
    assert (np.isclose(ours, space.low) | np.isclose(ours, space.high)).any()  # the bounds are part of it
    assert not (np.isclose(ours, space.low) | np.isclose(ours, space.high)).all()


def test_export_cli_checks_arguments_before_writing(tmp_path, capsys):
    assert cli.main(["export", "--model", str(tmp_path / "none.zip"), "--out", str(tmp_path / "p.onnx")]) == 2
    assert "--model: no such file" in capsys.readouterr().err
    assert cli.main(["export", "--model", "x.zip", "--out", str(tmp_path / "p.txt")]) == 2
    assert "--out" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_export_cli_writes_a_checked_graph(tmp_path, capsys):
    model, _ = saved_run(tmp_path, "ppo")
    out = tmp_path / "sub" / "p.onnx"
    assert cli.main(["export", "--model", str(model), "--out", str(out), "--check", "64"]) == 0
    assert out.is_file() and "differs from SB3's predict by at most" in capsys.readouterr().out


def test_a_file_that_is_not_an_export_is_refused(tmp_path):
    (tmp_path / "junk.onnx").write_bytes(b"not a graph")
    with pytest.raises(ConfigError, match="model: cannot read the ONNX graph"):
        rust_actions(tmp_path / "junk.onnx", np.zeros((1, 4), np.float32))
    with pytest.raises(ConfigError, match="cannot load"):
        OnnxPolicy(tmp_path / "junk.onnx")
    with pytest.raises(ConfigError, match="no such file"):
        OnnxPolicy(tmp_path / "none.onnx")
