"""The training tools of the default run: imitation of the oracle (DAgger), the difficulty
curriculum, and the per-run gallery switch they rest on."""

import json

import numpy as np
import pytest

from vl_gym import ConfigError, GalleryVectorEnv
from vl_gym.lab.evaluate import LearnedPolicy
from vl_gym.lab.train import train
from vl_gym.lab.train_config import load_train_config
from vl_gym.sb3 import GallerySB3VecEnv

BACK = np.array([-1.0, 0.0, 0.0, 0.0], np.float32)  # backwards at full speed: the time limit ends it


def _paper_centerline():
    env = GallerySB3VecEnv(1, gallery="paper")
    env.reset()
    return np.asarray(env.course(0)["centerline"])


@pytest.mark.parametrize("facade", ["sb3", "gymnasium"])
def test_set_gallery_applies_to_autoresets_and_keeps_running_episodes(facade):
    kw = dict(gallery={"kind": "random", "length_m": [4.0, 4.0]}, max_episode_steps=6)
    env = GallerySB3VecEnv(2, **kw) if facade == "sb3" else GalleryVectorEnv(2, **kw)
    env.reset(**({} if facade == "sb3" else {"seed": 0}))
    first = np.asarray(env.course(0)["centerline"])
    with pytest.raises(ConfigError, match="difficulty"):
        env.set_gallery({"kind": "random", "difficulty": 2.0})
    env.set_gallery("paper")
    np.testing.assert_array_equal(env.course(0)["centerline"], first)  # the running episode keeps its own
    for _ in range(7):  # six steps end it; the next-step autoreset of Gymnasium needs one more
        env.step(np.tile(BACK, (2, 1)))
    np.testing.assert_array_equal(env.course(0)["centerline"], _paper_centerline())
    env.set_gallery(None)
    env.reset(**({} if facade == "sb3" else {"seed": 0}))
    assert not np.array_equal(env.course(0)["centerline"], _paper_centerline()), "None: the config's galleries again"


def _cfg(tmp_path, **kw):
    kw = {"imitation": {"iterations": 0}, **kw}  # PPO alone unless a test asks for imitation
    cfg = load_train_config("configs/train/dagger_gallery.toml", name="tools", runs_dir=str(tmp_path), num_envs=8, **kw)
    cfg.algo_kwargs.update(n_steps=64, batch_size=256, n_epochs=1)
    cfg.eval.freq_steps, cfg.eval.n_galleries = 10**9, 4
    return cfg


@pytest.mark.slow
def test_imitation_fits_the_oracle_and_saves_a_loadable_run(tmp_path, monkeypatch):
    applied = []
    original = GallerySB3VecEnv.set_gallery
    monkeypatch.setattr(GallerySB3VecEnv, "set_gallery", lambda self, g=None: (applied.append(g), original(self, g)))
    # 4 m courses: the oracle's episodes end within the first iteration's 128 steps per env.
    env = {"gallery": {"kind": "random", "length_m": [4.0, 4.0]}}
    imitation = {
        "iterations": 2,
        "steps_per_iteration": 1024,
        "epochs": 4,
        "teacher": "oracle",
        "centring_weight": 0.5,
        "galleries_per_iteration": 6,
    }
    cfg = _cfg(tmp_path, total_timesteps=0, env=env, imitation=imitation)
    run = train(cfg, progress=False)
    # Each iteration flies its own pool of fresh galleries of the env's generator, then the env's own again.
    pools, restored = applied[:-1], applied[-1]
    assert [p["kind"] for p in pools] == ["pool", "pool"] and restored is None
    assert pools[0]["seed"] != pools[1]["seed"] and pools[0]["size"] == 6
    assert pools[0]["random"]["length_m"] == [4.0, 4.0]
    hist = json.loads((run / "imitation.json").read_text())
    assert [(h["iteration"], h["beta"], h["samples"]) for h in hist] == [(0, 1.0, 1024), (1, 0.5, 2048)]
    assert hist[0]["episodes"] > 0 and hist[0]["success"] >= 0.9, "the oracle drives the first iteration"
    assert hist[0]["loss"] < hist[0]["loss_before"], "fitting moves the student's actions toward the labels"
    # The held-out success after every iteration, against env steps: the imitation stage's curve.
    assert [h["env_steps"] for h in hist] == [1024, 2048]
    assert all(0.0 <= h["eval_success"] <= 1.0 for h in hist)
    assert (run / "learning_curve.png").stat().st_size > 0
    pol = LearnedPolicy(run / "model.zip")
    act, _ = pol.predict(np.zeros((2, pol.model.observation_space.shape[0]), np.float32))
    assert act.shape == (2, 4)
    assert pol.model.policy.log_std.detach().mean().item() == pytest.approx(cfg.imitation.log_std)


def test_ended_episodes_fly_mutants_of_the_generator_drawn_from_the_imitation_streams():
    from stable_baselines3.common.vec_env import VecNormalize

    from vl_gym.lab import adversarial
    from vl_gym.lab.imitation import Mutants
    from vl_gym.lab.mutants import walls_gallery

    env = VecNormalize(GallerySB3VecEnv(3, gallery={"kind": "random", "length_m": [5.0, 5.0]}))
    obs = env.reset()
    walls = lambda i: walls_gallery(env.unwrapped.course(i))["walls"]  # noqa: E731
    before = [walls(i) for i in range(3)]
    mutants = Mutants(env, share=1.0, seed=4, n_parents=6)
    # Its parents are the generator's galleries of the "imitation" streams, never the evaluation's.
    theirs = adversarial.parents({}, [], 6, 4, "imitation", {"length_m": [5.0, 5.0]})
    assert [g for _, g in mutants.parents] == [g for _, g in theirs]
    evaluation = adversarial.parents({}, [], 6, 4, generator={"length_m": [5.0, 5.0]})
    assert all(a["walls"] != b["walls"] for (_, a), (_, b) in zip(mutants.parents, evaluation))
    mutants.replace(obs, np.array([0, 2]))
    assert mutants.flown == 2
    parents = [g["walls"] for _, g in mutants.parents]
    for i in (0, 2):
        assert walls(i) != before[i] and walls(i) not in parents, "a mutant, not a parent"
        np.testing.assert_array_equal(env.get_original_obs()[i], env.unwrapped.batch.obs[i])
        np.testing.assert_allclose(obs[i], env.normalize_obs(env.unwrapped.batch.obs[i]))
    assert walls(1) == before[1], "an env whose episode runs keeps its course"


def test_failed_galleries_are_replayed_as_they_were_and_once():
    from stable_baselines3.common.vec_env import VecNormalize

    from vl_gym.lab.imitation import Mutants
    from vl_gym.lab.mutants import walls_gallery

    env = VecNormalize(GallerySB3VecEnv(3, gallery={"kind": "random", "length_m": [5.0, 5.0]}))
    obs = env.reset()
    walls = lambda i: walls_gallery(env.unwrapped.course(i))["walls"]  # noqa: E731
    failed = walls(0)
    mutants = Mutants(env, share=1.0, seed=4, n_parents=6, replay=1.0)
    # Env 0's episode failed, env 1's ended well: both fly env 0's gallery next, as it was.
    mutants.replace(obs, np.array([0, 1]), np.array([0]))
    assert walls(0) == failed and walls(1) == failed and mutants.replayed == 2
    np.testing.assert_allclose(obs[1], env.normalize_obs(env.unwrapped.batch.obs[1]))
    # A replay that fails again is not kept twice.
    mutants.replace(obs, np.array([0]), np.array([0]))
    assert len(mutants.failures) == 1 and mutants.replayed == 3


def test_one_env_reset_onto_walls_that_cross_raises_and_changes_nothing():
    # Mutants relies on it: a mutant the core refuses leaves the env's episode as it was.
    env = GallerySB3VecEnv(2, gallery="paper")
    env.reset()
    env.step(np.zeros((2, 4), np.float32))
    obs, course = env.batch.obs.copy(), env.course(0)
    crossing = {
        "kind": "walls",
        "walls": [{"solid": "left", "points": [[0, 1], [5, -1]]}, {"solid": "right", "points": [[0, -1], [5, 1]]}],
        "centerline": [[0, 0], [5, 0]],
    }
    with pytest.raises(ConfigError) as e:
        env.batch.reset_one(0, crossing)
    assert e.value.key == "gallery.walls[1]"
    np.testing.assert_array_equal(env.batch.obs, obs)
    assert env.course(0) == course


@pytest.mark.slow
@pytest.mark.parametrize("promote_at, widths", [(0.0, [0.25, 0.5, 0.75, 1.0]), (1.0, [0.25])])
def test_curriculum_widens_the_difficulty_as_episodes_succeed(tmp_path, monkeypatch, promote_at, widths):
    applied = []
    original = GallerySB3VecEnv.set_gallery

    def record(self, gallery=None):
        applied.append(gallery)
        original(self, gallery)

    monkeypatch.setattr(GallerySB3VecEnv, "set_gallery", record)
    curriculum = {"enabled": True, "start": 0.25, "step": 0.25, "promote_at": promote_at, "window": 1}
    env = {"gallery": {"kind": "random", "difficulty": 0.0, "difficulty_max": 1.0}, "max_episode_steps": 5}
    train(_cfg(tmp_path, total_timesteps=1024, env=env, curriculum=curriculum), progress=False)
    # Truncated episodes never succeed: with promote_at 0 each one promotes, with 1 none does.
    assert [g["difficulty_max"] for g in applied] == widths
    assert all(g["difficulty"] == 0.0 and g["kind"] == "random" for g in applied)


def test_training_tool_configs_are_checked():
    with pytest.raises(ValueError, match="imitation.iterations"):
        load_train_config(None, imitation={"iterations": -1})
    with pytest.raises(ValueError, match=r"imitation.noise_std: must be in"):
        load_train_config(None, imitation={"iterations": 1, "noise_std": 5.0})
    with pytest.raises(ValueError, match="imitation: needs algo = 'ppo'"):
        load_train_config(None, algo="sac", imitation={"iterations": 1})
    with pytest.raises(ValueError, match="curriculum: needs a random gallery"):
        load_train_config(None, env={"gallery": "paper"}, curriculum={"enabled": True})
    with pytest.raises(ValueError, match="imitation.mutant_share: mutates the generator's galleries"):
        load_train_config(None, env={"gallery": "paper"}, imitation={"iterations": 1, "mutant_share": 0.3})
    with pytest.raises(ValueError, match=r"imitation.mutant_share: must be in \[0, 1\]"):
        load_train_config(None, imitation={"iterations": 1, "mutant_share": 1.5})
    with pytest.raises(ValueError, match=r"curriculum.rate: unknown key"):
        load_train_config(None, curriculum={"rate": 1})
    with pytest.raises(ValueError, match="total_timesteps: must be an integer >= 1"):
        load_train_config(None, total_timesteps=0)
    assert load_train_config(None, total_timesteps=0, imitation={"iterations": 1}).total_timesteps == 0


def test_one_batch_of_many_galleries_flies_each_as_alone():
    # The evaluation runs every set in one batch per planner; each env's episode (its own
    # gallery and seed, ending at its own time) must be the one it flies alone.
    from vl_gym.config import suite_galleries
    from vl_gym.lab.evaluate import EVAL_SEED, PLANNERS
    from vl_gym.lab.rollout import run_batch

    suite = f"suite:{next(iter(suite_galleries()))}"
    episodes = [(suite, EVAL_SEED), ({"kind": "random", "difficulty": 0.8}, EVAL_SEED + 3), ("paper", EVAL_SEED)]
    for name in ("geometric", "paper"):
        rows, traj = run_batch(PLANNERS[name], {}, EVAL_SEED, 3, record=3, galleries=episodes)
        assert len({r["time_to_exit_s"] for r in rows}) == 3, "episodes end at different times"
        for (gallery, seed), row, tr in zip(episodes, rows, traj):
            alone, tr_alone = run_batch(PLANNERS[name], {"gallery": gallery}, seed, 1, record=1)
            assert row == alone[0]
            assert np.array_equal(tr["positions"], tr_alone[0]["positions"])
    with pytest.raises(ValueError, match="galleries has 1 entries"):
        run_batch(PLANNERS["paper"], {}, EVAL_SEED, 2, galleries=episodes[:1])


class _Backwards:
    """A student that fails every gallery (the time limit ends its episodes)."""

    def __init__(self, env):
        pass

    def predict(self, obs, deterministic=True):
        return np.tile(BACK, (len(obs), 1)), None


def test_hard_levels_keep_the_certified_galleries_the_student_does_worst_on():
    from stable_baselines3.common.vec_env import VecNormalize

    from vl_gym.lab import adversarial
    from vl_gym.lab.hard_levels import HardLevels

    env = VecNormalize(GallerySB3VecEnv(2, gallery={"kind": "random", "length_m": [4.0, 4.0]}))
    env.reset()
    hard = HardLevels(env, seed=3, candidates=4, size=3, log=lambda _: None)
    assert hard.draw() is None, "nothing held before the first refresh"
    found = hard.refresh(_Backwards)
    assert found["levels"] == 3 and found["failed"] == 3 and found["tried"] >= 3
    for level in hard.levels:
        assert level["score"] == -1.0 and adversarial.certified(adversarial.certificate(level["gallery"], {}))
    assert hard.draw() in [lv["gallery"] for lv in hard.levels]
    found = hard.refresh(_Backwards)
    assert found["tried"] > 3, "the held levels, their edits and fresh ones are flown again"


def test_hard_share_and_mutant_share_share_the_episodes():
    with pytest.raises(ConfigError, match="imitation.hard_share"):
        load_train_config("configs/train/dagger_gallery.toml", imitation={"hard_share": 0.8, "mutant_share": 0.3})


@pytest.mark.slow
def test_rl_replays_the_hard_levels_it_renews_against_the_policy(tmp_path, monkeypatch):
    from vl_gym.lab import hard_levels

    started = []
    original = hard_levels.start_on
    monkeypatch.setattr(hard_levels, "start_on", lambda env, i, g, obs: (started.append(g), original(env, i, g, obs)))
    env = {"gallery": {"kind": "random", "length_m": [3.0, 3.0]}}
    curriculum = {"hard_share": 1.0, "hard_every_steps": 512, "hard_candidates": 4, "hard_size": 2}
    cfg = load_train_config("configs/train/ppo_levels.toml", name="levels", runs_dir=str(tmp_path), num_envs=8)
    cfg.total_timesteps, cfg.env, cfg.curriculum.enabled = 2048, {**cfg.env, **env}, False
    for k, v in curriculum.items():
        setattr(cfg.curriculum, k, v)
    cfg.algo_kwargs.update(n_steps=64, batch_size=256, n_epochs=1)
    cfg.eval.freq_steps, cfg.eval.n_galleries = 10**9, 4
    train(cfg, progress=False)
    assert started, "ended episodes start on the held levels"
    assert all("walls" in g for g in started)
