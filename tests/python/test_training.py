"""Training and evaluation end to end on tiny budgets."""

import json

import numpy as np
import pytest

from vl_gym import cli
from vl_gym.evaluate import LearnedPolicy, evaluate
from vl_gym.train import load_train_config, train

TINY = dict(total_timesteps=2048, num_envs=8)


def _cfg(tmp_path, name="tiny", **kw):
    cfg = load_train_config("configs/train/ppo_gallery.toml", name=name, runs_dir=str(tmp_path), **{**TINY, **kw})
    cfg["algo_kwargs"].update(n_steps=64, batch_size=256, n_epochs=1)
    cfg["eval"].update(freq_steps=1024, n_galleries=4)
    cfg["checkpoint_freq_steps"] = 1024
    return cfg


def test_short_training_saves_loads_and_logs(tmp_path):
    run = train(_cfg(tmp_path), progress=False)
    for f in [
        "model.zip",
        "vecnormalize.pkl",
        "config.json",
        "summary.json",
        "monitor.csv",
        "evaluations.npz",
        "learning_curve.png",
    ]:
        assert (run / f).exists(), f
    assert list((run / "checkpoints").glob("model_*_steps.zip"))
    assert any((run / "tb").iterdir())
    summary = json.loads((run / "summary.json").read_text())
    assert summary["total_timesteps"] >= 2048 and 0 < summary["env_share_of_wall_time"] < 1
    pol = LearnedPolicy(run / "model.zip")
    act, _ = pol.predict(np.zeros((3, pol.model.observation_space.shape[0]), np.float32))
    assert act.shape == (3, 4)


def test_resume_from_checkpoint(tmp_path):
    run = train(_cfg(tmp_path), progress=False)
    ckpt = sorted((run / "checkpoints").glob("model_*_steps.zip"))[-1]
    cfg = _cfg(tmp_path, name="resumed", total_timesteps=1024)
    run2 = train(cfg, resume=str(ckpt), progress=False)
    assert json.loads((run2 / "summary.json").read_text())["total_timesteps"] > 2048


def test_seeded_training_is_reproducible(tmp_path):
    a = LearnedPolicy(train(_cfg(tmp_path, name="a"), progress=False) / "model.zip")
    b = LearnedPolicy(train(_cfg(tmp_path, name="b"), progress=False) / "model.zip")
    obs = np.random.default_rng(0).normal(size=(5, a.model.observation_space.shape[0])).astype(np.float32)
    np.testing.assert_array_equal(a.predict(obs)[0], b.predict(obs)[0])


def test_evaluate_writes_report(tmp_path):
    run = train(_cfg(tmp_path), progress=False)
    report = evaluate(str(run / "model.zip"), n_galleries=3, difficulties=(0.0, 0.5), out=tmp_path / "ev")
    text = report.read_text()
    for planner in ("learned", "PaperSchedule", "GeometricPlanner"):
        assert planner in text
    for f in ["episodes.csv", "summary.csv", "trajectories.png", "theta.png", "success_vs_difficulty.png"]:
        assert (tmp_path / "ev" / f).exists(), f
    rows = (tmp_path / "ev" / "episodes.csv").read_text().splitlines()
    assert len(rows) == 1 + 3 * (1 + 2 * 3)


def test_bad_training_configs(tmp_path):
    with pytest.raises(ValueError, match="algo"):
        load_train_config(None, algo="dqn")
    bad = tmp_path / "bad.toml"
    bad.write_text("lerning_rate = 1\n")
    with pytest.raises(ValueError, match="lerning_rate"):
        load_train_config(bad)
    with pytest.raises(ValueError, match="does not exist"):
        load_train_config(tmp_path / "missing.toml")
    assert cli.main(["evaluate", "--model", str(tmp_path / "nope.zip")]) == 2


def test_sac_config_trains(tmp_path):
    cfg = load_train_config(
        "configs/train/sac_gallery.toml", name="sac", runs_dir=str(tmp_path), total_timesteps=600, num_envs=2
    )
    cfg["algo_kwargs"].update(learning_starts=100, batch_size=32, buffer_size=1000)
    cfg["eval"].update(freq_steps=10_000, n_galleries=2)
    run = train(cfg, progress=False)
    pol = LearnedPolicy(run / "model.zip")
    assert pol.predict(np.zeros(pol.model.observation_space.shape, np.float32))[0].shape == (4,)
