"""Interrupted runs resume: DAgger's checkpoint after every iteration, ``train --resume RUN_DIR``
ending exactly as the uninterrupted run, and its TensorBoard scalars."""

import json
import os

import numpy as np
import pytest
import torch as th

from vl_gym import ConfigError, cli
from vl_gym.lab import checkpoint, imitation
from vl_gym.lab.evaluate import LearnedPolicy
from vl_gym.lab.train import train
from vl_gym.lab.train_config import load_train_config

ITERATIONS = 3


def _cfg(tmp_path, name, total_timesteps=0, **imitation_kw):
    """A tiny DAgger run: 4 envs, 3 iterations of 512 steps, mutants and replays of failures on."""
    dagger = {
        "iterations": ITERATIONS,
        "steps_per_iteration": 512,
        "epochs": 2,
        "batch_size": 256,
        "mutant_share": 0.5,
        "replay_failures": 0.5,
        "save_dataset": True,
        **imitation_kw,
    }
    env = {"gallery": {"kind": "random", "length_m": [3.0, 3.0]}}
    cfg = load_train_config(
        "configs/train/dagger_gallery.toml",
        name=name,
        runs_dir=str(tmp_path),
        num_envs=4,
        num_threads=1,
        total_timesteps=total_timesteps,
        env=env,
        imitation=dagger,
    )
    cfg.eval.n_galleries = 4
    cfg.algo_kwargs.update(n_steps=64, batch_size=256)
    return cfg


class Interrupt(KeyboardInterrupt):
    pass


def _interrupt_after(monkeypatch, k):
    """Ctrl-C right after the checkpoint of iteration ``k`` (1-based) is written."""
    real = imitation.save_state

    def save_then_stop(path, state):
        real(path, state)
        if state["iteration"] == k:
            raise Interrupt

    monkeypatch.setattr(imitation, "save_state", save_then_stop)


def _parameters(run):
    return {k: v.detach().clone() for k, v in LearnedPolicy(run / "model.zip").model.policy.state_dict().items()}


# With hard levels, the oracle teaches on them and their RNG and levels are checkpointed too.
HARD = {"hard_share": 0.25, "mutant_share": 0.25, "hard_candidates": 2, "hard_size": 2}
THEN_PPO = {"total_timesteps": 512}  # two PPO rollouts after DAgger: they match too


@pytest.mark.slow
@pytest.mark.parametrize("extra", [THEN_PPO, HARD], ids=["mutants_then_ppo", "hard_levels"])
def test_interrupted_dagger_resumes_bit_identical(tmp_path, monkeypatch, extra):
    whole = train(_cfg(tmp_path, "whole", **extra), progress=False)
    k = 2
    _interrupt_after(monkeypatch, k)
    cfg = _cfg(tmp_path, "cut", **extra)
    with pytest.raises(Interrupt):
        train(cfg, progress=False)
    cut = tmp_path / "cut"
    # Ctrl-C left a whole checkpoint and no temporary file.
    assert sorted(p.name for p in cut.iterdir() if p.name.startswith("imitation_")) == [checkpoint.FILE]
    saved = th.load(cut / checkpoint.FILE, weights_only=False)
    assert saved["iteration"] == k and len(saved["history"]) == k
    assert len(saved["obs"]) == k * 512 and saved["mutants"]["counts"][0] > 0
    if "hard_share" in extra:
        assert saved["hard"]["levels"] and all("hard_levels" in h for h in saved["history"])
    monkeypatch.undo()
    assert cli.main(["train", "--resume", str(cut), "--no-progress"]) == 0
    a, b = _parameters(whole), _parameters(cut)
    assert a.keys() == b.keys()
    diff = max((a[p] - b[p]).abs().max().item() for p in a)
    print(f"compared {len(a)} parameter tensors ({sum(v.numel() for v in a.values())} values): max |diff| {diff}")
    assert diff == 0.0
    for p in a:
        assert th.equal(a[p], b[p]), p
    da, db = np.load(whole / "imitation_data.npz"), np.load(cut / "imitation_data.npz")
    assert da["obs"].shape == (ITERATIONS * 512, da["obs"].shape[1])
    np.testing.assert_array_equal(da["obs"], db["obs"])
    np.testing.assert_array_equal(da["actions"], db["actions"])
    ha, hb = (json.loads((r / "imitation.json").read_text()) for r in (whole, cut))
    untimed = lambda r: {k: untimed(v) if isinstance(v, dict) else v for k, v in r.items() if k != "seconds"}  # noqa: E731
    drop = lambda h: [untimed(r) for r in h]  # noqa: E731
    assert drop(ha) == drop(hb) and len(ha) == ITERATIONS
    na, nb = (LearnedPolicy(r / "model.zip").vec_normalize.obs_rms for r in (whole, cut))
    np.testing.assert_array_equal(na.mean, nb.mean)
    np.testing.assert_array_equal(na.var, nb.var)
    if "total_timesteps" in extra:
        summaries = [json.loads((r / "summary.json").read_text()) for r in (whole, cut)]
        assert [s["total_timesteps"] for s in summaries] == [512, 512]


@pytest.mark.slow
def test_dagger_writes_tensorboard_scalars_per_iteration(tmp_path):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    run = train(_cfg(tmp_path, "tb", mutant_share=0.0, replay_failures=0.0, save_dataset=False), progress=False)
    acc = EventAccumulator(str(run / "tb" / "dagger"))
    acc.Reload()
    tags = set(acc.Tags()["scalars"])
    for key in ("loss_before", "loss", "success", "eval_success", "beta", "samples", "env_steps"):
        assert f"dagger/{key}" in tags, key
    beta = acc.Scalars("dagger/beta")
    assert [e.step for e in beta] == [512, 1024, 1536]
    assert [e.value for e in beta] == pytest.approx([1.0, 0.5, 0.25])
    hist = json.loads((run / "imitation.json").read_text())
    assert [e.value for e in acc.Scalars("dagger/loss")] == pytest.approx([h["loss"] for h in hist])


def test_a_checkpoint_of_other_settings_is_refused_naming_resume(tmp_path):
    path = tmp_path / checkpoint.FILE
    checkpoint.save_state(path, {"settings": {"seed": 0, "num_envs": 4, "imitation": {}}})
    assert not os.path.exists(str(path) + ".tmp")
    with pytest.raises(ConfigError, match=r"--resume.*other settings: seed"):
        checkpoint.load_state(path, {"seed": 1, "num_envs": 4, "imitation": {}})
    path.write_bytes(b"not a checkpoint")
    with pytest.raises(ConfigError, match="--resume: cannot read the DAgger checkpoint"):
        checkpoint.load_state(path, {})


def test_iteration_seeds_start_from_the_train_streams_and_differ_per_iteration():
    from vl_gym.lab.seeds import STREAM_BASE, stream_seeds

    assert checkpoint.iteration_seeds(3, 0, 4) == stream_seeds(3, 4, "train")
    later = [checkpoint.iteration_seeds(3, it, 4) for it in (1, 2)]
    assert later[0] == checkpoint.iteration_seeds(3, 1, 4)  # a function of (seed, iteration) alone
    assert len({s for ss in [stream_seeds(3, 4, "train"), *later] for s in ss}) == 12
    assert all(STREAM_BASE <= s < 2**63 for ss in later for s in ss)


def test_resume_in_place_refuses_overrides_naming_them(tmp_path, capsys):
    (tmp_path / "run").mkdir()
    (tmp_path / "run" / "config.json").write_text("{}")
    assert cli.main(["train", "--resume", str(tmp_path / "run"), "--seed", "3"]) == 2
    assert "--seed: a run resumed in place" in capsys.readouterr().err
    assert cli.main(["train", "--resume", str(tmp_path)]) == 2
    assert "holds no config.json: not a run folder" in capsys.readouterr().err


@pytest.mark.slow
def test_interrupted_ppo_run_resumes_in_place_to_its_budget(tmp_path, monkeypatch):
    from stable_baselines3.common.callbacks import CheckpointCallback

    cfg = _cfg(tmp_path, "ppo", total_timesteps=2048, iterations=0)
    cfg.checkpoint_freq_steps = 1024
    real = CheckpointCallback.on_step

    def step_then_stop(self):  # Ctrl-C right after the first checkpoint
        out = real(self)
        if list((tmp_path / "ppo" / "checkpoints").glob("model_*_steps.zip")):
            raise Interrupt
        return out

    monkeypatch.setattr(CheckpointCallback, "on_step", step_then_stop)
    with pytest.raises(Interrupt):
        train(cfg, progress=False)
    run = tmp_path / "ppo"
    assert not (run / "model.zip").exists()
    assert [p.name for p in (run / "checkpoints").glob("*.zip")] == ["model_1024_steps.zip"]
    monkeypatch.undo()
    assert cli.main(["train", "--resume", str(run), "--no-progress"]) == 0
    assert json.loads((run / "summary.json").read_text())["total_timesteps"] == 2048, "the run's budget, not more"
    assert (run / "checkpoints" / "model_2048_steps.zip").exists()
    assert (run / "before_resume_1.monitor.csv").exists() and (run / "monitor.csv").exists()
