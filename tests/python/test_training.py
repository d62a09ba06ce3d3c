"""Training and evaluation end to end on tiny budgets; the typed training config."""

import json
import math
from dataclasses import asdict

import numpy as np
import pytest

import vl_gym
from vl_gym import ConfigError, cli
from vl_gym.lab import plots
from vl_gym.lab.curriculum import CurriculumConfig
from vl_gym.lab.evaluate import LearnedPolicy, evaluate
from vl_gym.lab.imitation import ImitationConfig
from vl_gym.lab.seeds import stream_seeds
from vl_gym.lab.train import train
from vl_gym.lab.train_config import HELD_OUT_SEED, EvalConfig, NormalizeConfig, TrainConfig, load_train_config

TINY = dict(total_timesteps=2048, num_envs=8, imitation={"iterations": 0})  # RL alone
STATIONS = {"features_extractor_class": "stations"}


def _cfg(tmp_path, name="tiny", **kw):
    cfg = load_train_config("configs/train/dagger_gallery.toml", name=name, runs_dir=str(tmp_path), **{**TINY, **kw})
    cfg.algo_kwargs.update(n_steps=64, batch_size=256, n_epochs=1)
    cfg.eval.freq_steps, cfg.eval.n_galleries = 1024, 4
    cfg.checkpoint_freq_steps = 1024
    return cfg


@pytest.mark.slow
def test_short_training_saves_loads_and_logs(tmp_path):
    from stable_baselines3.common.monitor import load_results

    cfg = _cfg(tmp_path)
    run = train(cfg, progress=False)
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
    assert json.loads((run / "config.json").read_text()) == asdict(cfg)
    assert len(load_results(str(run))) > 0  # the monitor log SB3 reads back (the learning curve's source)
    assert list((run / "checkpoints").glob("model_*_steps.zip"))
    assert any((run / "tb").iterdir())
    summary = json.loads((run / "summary.json").read_text())
    assert summary["total_timesteps"] >= 2048 and 0 < summary["env_share_of_wall_time"] < 1
    streams = json.loads((run / "streams.json").read_text())
    assert streams["train"] == stream_seeds(cfg.seed, cfg.num_envs, "train")
    assert streams["eval"] == stream_seeds(cfg.eval.seed, cfg.eval.n_galleries, "eval")
    assert streams["note"].startswith("training galleries: SeedSequence(0, spawn_key=(0,)).spawn(8)")
    pol = LearnedPolicy(run / "model.zip")
    assert pol.train_config == cfg
    act, _ = pol.predict(np.zeros((3, pol.model.observation_space.shape[0]), np.float32))
    assert act.shape == (3, 4)


@pytest.mark.slow
def test_resume_from_checkpoint(tmp_path):
    run = train(_cfg(tmp_path), progress=False)
    ckpt = sorted((run / "checkpoints").glob("model_*_steps.zip"))[-1]
    cfg = _cfg(tmp_path, name="resumed", total_timesteps=1024)
    run2 = train(cfg, resume=str(ckpt), progress=False)
    assert json.loads((run2 / "summary.json").read_text())["total_timesteps"] > 2048


@pytest.mark.slow
def test_seeded_training_is_reproducible(tmp_path):
    a = LearnedPolicy(train(_cfg(tmp_path, name="a"), progress=False) / "model.zip")
    b = LearnedPolicy(train(_cfg(tmp_path, name="b"), progress=False) / "model.zip")
    obs = np.random.default_rng(0).normal(size=(5, a.model.observation_space.shape[0])).astype(np.float32)
    np.testing.assert_array_equal(a.predict(obs)[0], b.predict(obs)[0])


@pytest.mark.slow
def test_evaluate_writes_report(tmp_path):
    run = train(_cfg(tmp_path), progress=False)
    suite = ["paper", "early_neck"]
    report = evaluate(str(run / "model.zip"), n_galleries=1, difficulties=(0.0, 0.5), out=tmp_path / "ev", suite=suite)
    text = report.read_text()
    for planner in ("learned", "paper", "geometric", "centreline", "oracle"):
        assert f"| {planner} |" in text
    for f in [
        "episodes.csv",
        "summary.csv",
        "evaluation.json",
        "suite.png",
        "success_by_family.png",
        "trajectories.png",
    ]:
        assert (tmp_path / "ev" / f).exists(), f
    rows = (tmp_path / "ev" / "episodes.csv").read_text().splitlines()
    assert len(rows) == 1 + 5 * (len(suite) + len(vl_gym.config.FAMILIES) * 2 + 1)
    result = json.loads((tmp_path / "ev" / "evaluation.json").read_text())
    assert (
        set(result["suite"])
        == set(result["random"])
        == set(result["paper"])
        == {"learned", "paper", "geometric", "centreline", "oracle"}
    )


def test_evaluate_the_baselines_alone(tmp_path):
    out = tmp_path / "ev"
    evaluate(
        None, n_galleries=1, difficulties=(0.0,), out=out, suite=["paper", "wide_open"], json_path=tmp_path / "h.json"
    )
    result = json.loads((tmp_path / "h.json").read_text())
    assert result == json.loads((out / "evaluation.json").read_text())
    assert "training galleries: SeedSequence(seed, spawn_key=(0,)).spawn(num_envs)" in (out / "report.md").read_text()
    assert result["suite"]["oracle"] == 1.0 and result["n_random"] == len(vl_gym.config.FAMILIES)
    assert result["suite_by_gallery"]["oracle"] == {"paper": 1.0, "wide_open": 1.0}
    assert result["paper"]["geometric"]["success"] == 1.0 and result["paper"]["geometric"]["time_to_exit_s"] < 20


def test_footprint_steps_are_spaced_by_distance():
    # The centroid moves 0.125 m a step for 29 steps (3.625 m), then stands still: a footprint
    # every 0.5 m, and the last in place of the one at 3.5 m (less than 0.25 m before it).
    x = np.r_[0.125 * np.arange(30), np.full(20, 3.625)]
    pos = np.stack([np.c_[x, np.full_like(x, y)] for y in (-0.1, 0.0, 0.1)], axis=1)
    assert plots.footprint_steps(pos, 0.5).tolist() == [0, 4, 8, 12, 16, 20, 24, 49]
    assert plots.footprint_steps(pos, 10.0).tolist() == [0, 49]
    assert plots.footprint_steps(pos[:1], 0.5).tolist() == [0]


def test_evaluation_figures_draw_the_formation(tmp_path):
    import matplotlib
    from matplotlib.collections import LineCollection, PatchCollection

    from vl_gym.config import FAMILIES
    from vl_gym.lab.evaluate import EVAL_SEED, PLANNERS
    from vl_gym.lab.rollout import run_batch

    planners = ["geometric", "paper"]
    trajs = {}
    for p in planners:
        _, traj = run_batch(
            PLANNERS[p], {}, EVAL_SEED, 2, record=2, galleries=[("suite:early_neck", EVAL_SEED), ("paper", EVAL_SEED)]
        )
        trajs.update({("early_neck", p): traj[0], ("paper", p): traj[1]})
    tr = trajs[("early_neck", "geometric")]
    assert tr["radius_m"] == 0.03 and tr["links"] == [[0, 1, 2, 3, 4], [4, 5, 6, 7, 8]] and tr["theta_min_deg"] == 60
    assert tr["success"] == 1.0 and not trajs[("early_neck", "paper")]["success"]  # PaperSchedule folds too late
    by_family = {p: {f: {"success": 1.0, "ci95": (0.5, 1.0)} for f in FAMILIES} for p in planners}
    paths = plots.save_evaluation_figures(trajs, by_family, ["early_neck"], planners, tmp_path)
    names = ["suite.png", "suite_footprints.png", "success_by_family.png", "trajectories.png", "theta.png"]
    assert [p.name for p in paths] == names
    assert all(5_000 < p.stat().st_size < 3_000_000 for p in paths)

    fig, ax = plots.pyplot().subplots()
    steps = plots.draw_footprints(ax, tr, every_m=1.0)
    travelled = np.linalg.norm(np.diff(tr["positions"].mean(axis=1), axis=0), axis=1).sum()
    assert travelled // 1 + 1 <= len(steps) <= travelled // 1 + 2  # the first, one a metre, the last
    assert steps[0] == 0 and steps[-1] == len(tr["positions"]) - 1
    (discs,) = [c for c in ax.collections if isinstance(c, PatchCollection)]
    (links,) = [c for c in ax.collections if isinstance(c, LineCollection)]
    assert len(discs.get_paths()) == 9 * len(steps) and len(links.get_segments()) == 8 * len(steps)
    first = discs.get_paths()[0].get_extents()  # agent 0 at the start: a disc of the agents' radius
    np.testing.assert_allclose([first.width, first.height], [0.06, 0.06], rtol=1e-3)
    np.testing.assert_allclose([first.x0 + 0.03, first.y0 + 0.03], tr["positions"][0, 0], atol=1e-6)
    # Coloured by theta_1: straight (180 deg) at the start, folded (the neck) somewhere between.
    colours = discs.get_facecolors()[::9]  # agent 0's, one per footprint
    np.testing.assert_allclose(colours[0], matplotlib.colormaps[plots.FOOTPRINT_CMAP](1.0))
    assert len({tuple(c) for c in colours}) > 2
    assert (discs.get_facecolors().reshape(len(steps), 9, 4) == colours[:, None]).all()  # a colour per footprint
    assert len(plots.draw_footprints(ax, {**tr, "links": None}, every_m=1e9)) == 2  # the first and the last
    assert len(ax.collections[-2].get_segments()) == 2 * 8  # no links: one chain in agent order
    plots.pyplot().close(fig)

    # Two galleries' blocks (two panels each, 3.7 in tall), too wide for one row, too tall for one page.
    blocks = [(g, [(p, trajs[(g, p)]) for p in planners]) for g in ("early_neck", "paper")]
    pages = plots.save_footprint_pages(blocks, tmp_path, "pages", width_in=8, height_in=5)
    assert [p.name for p in pages] == ["pages_1.png", "pages_2.png"]


def test_wilson_interval():
    from vl_gym.lab.evaluate import wilson

    lo, hi = wilson(0, 10)
    assert lo == 0.0 and abs(hi - 0.2775) < 1e-3
    lo, hi = wilson(10, 10)
    assert abs(lo - 0.7225) < 1e-3 and abs(hi - 1.0) < 1e-12
    lo, hi = wilson(50, 100)
    assert abs(lo - 0.4038) < 1e-3 and abs(hi - 0.5962) < 1e-3


def test_t_interval_holds_for_any_number_of_seeds():
    from vl_gym.lab.evaluate import t_interval, wilson

    # 12 seeds: Student's t with 11 degrees of freedom, 2.200985 (two-sided 95 %; tables), not
    # the normal's 1.96 a table of 10 entries fell back to (an interval 11 % too narrow).
    values = [0.0, 1.0] * 6
    sd = math.sqrt(12 * 0.25 / 11)
    m, lo, hi = t_interval(values)
    assert m == 0.5
    assert abs((hi - lo) / 2 - 2.200985 * sd / math.sqrt(12)) < 1e-6
    # 3 seeds (4.302653) and 40 (2.022691), and a single run has no interval.
    for n, q in ((3, 4.302653), (40, 2.022691)):
        v = [float(i) for i in range(n)]
        sd = float(np.std(v, ddof=1))
        m, lo, hi = t_interval(v)
        assert abs((hi - lo) / 2 - q * sd / math.sqrt(n)) < 1e-5
    m, lo, hi = t_interval([0.7])
    assert m == 0.7 and math.isnan(lo) and math.isnan(hi)
    # The Wilson interval at 12 trials, 9 successes: 0.4677 .. 0.9111 (z = 1.959964).
    lo, hi = wilson(9, 12)
    assert abs(lo - 0.46769) < 1e-4 and abs(hi - 0.91108) < 1e-4


def test_train_config_defaults_and_file():
    # The defaults of the dict this dataclass replaced, key for key and in order (config.json keeps its layout).
    old_defaults = {
        "name": "dagger_gallery",
        "algo": "ppo",
        "seed": 0,
        "total_timesteps": 1_000_000,
        "num_envs": 32,
        "num_threads": 0,
        "device": "cpu",
        "env": {},
        "normalize": {"obs": True, "reward": True, "gamma": 0.99},
        "algo_kwargs": {},
        "eval": {"freq_steps": 100_000, "n_galleries": 64, "seed": HELD_OUT_SEED},
        "imitation": asdict(ImitationConfig()),  # new: off (iterations 0) unless configured
        "curriculum": asdict(CurriculumConfig()),  # new: off unless enabled
        "checkpoint_freq_steps": 250_000,
        "runs_dir": "runs",
    }
    assert list(asdict(TrainConfig()).items()) == list(old_defaults.items())
    assert load_train_config(None) == TrainConfig()
    cfg = load_train_config("configs/train/dagger_gallery.toml", seed=3, name=None)
    assert cfg.seed == 3 and cfg.name == "dagger_gallery" and cfg.total_timesteps == 0  # imitation alone
    assert cfg.imitation.iterations == 10 and cfg.num_envs == 64
    assert cfg.normalize == NormalizeConfig(obs=True, reward=True, gamma=0.99)
    assert cfg.eval == EvalConfig(freq_steps=100_000, n_galleries=64, seed=1_000_000)
    assert cfg.env["gallery"] == {"kind": "random", "difficulty": 0.25, "difficulty_max": 1.0}
    assert len(cfg.env["sensing"]["stations_m"]) == 13
    assert cfg.algo_kwargs["policy_kwargs"] == {
        "net_arch": [256, 256],
        **STATIONS,
        "features_extractor_kwargs": {"hidden": 32, "layers": 2},
    }


def test_nested_tables_merge_over_the_defaults(tmp_path):
    path = tmp_path / "c.toml"
    path.write_text("[eval]\nn_galleries = 8\n[normalize]\nreward = false\n[algo_kwargs]\nn_steps = 16\n")
    cfg = load_train_config(path, eval={"freq_steps": 10})
    assert cfg.eval == EvalConfig(freq_steps=10, n_galleries=8)
    assert cfg.normalize == NormalizeConfig(reward=False)
    assert cfg.algo_kwargs == {"n_steps": 16}


def test_bad_training_configs(tmp_path):
    with pytest.raises(ValueError, match="algo"):
        load_train_config(None, algo="dqn")
    bad = tmp_path / "bad.toml"
    bad.write_text("lerning_rate = 1\n")
    with pytest.raises(ValueError, match="lerning_rate: unknown training key"):
        load_train_config(bad)
    with pytest.raises(ValueError, match="lerning_rate: unknown training key"):
        load_train_config(None, lerning_rate=1)
    with pytest.raises(ValueError, match=r"eval.freq: unknown key; expected one of \['freq_steps', "):
        load_train_config(None, eval={"freq": 1})
    with pytest.raises(ValueError, match=r"normalize.observations: unknown key"):
        load_train_config(None, normalize={"observations": False})
    with pytest.raises(ValueError, match="num_envs: must be a positive integer"):
        load_train_config(None, num_envs=0)
    with pytest.raises(ValueError, match="total_timesteps: must be an integer >= 1"):
        load_train_config(None, total_timesteps=1.5)
    for key, kw in (
        ("eval.n_galleries", {"eval": {"n_galleries": 0}}),
        ("checkpoint_freq_steps", {"checkpoint_freq_steps": 0}),
    ):
        with pytest.raises(ValueError, match=f"{key}: must be a positive integer"):
            load_train_config(None, **kw)
    with pytest.raises(ValueError, match="eval.seed: must be a non-negative integer"):
        load_train_config(None, eval={"seed": -1})
    with pytest.raises(ValueError, match="config: no such file"):
        load_train_config(tmp_path / "missing.toml")
    assert cli.main(["evaluate", "--model", str(tmp_path / "nope.zip")]) == 2
    assert cli.main(["train", "--config", str(bad)]) == 2


@pytest.mark.parametrize(
    "overrides, key",
    [
        ({"imitation": {"batch_size": "big"}}, "imitation.batch_size"),  # a wrong type in [imitation]
        ({"imitation": {"save_dataset": 1}}, "imitation.save_dataset"),
        ({"imitation": {"teacher": "geometric"}}, "imitation.teacher"),
        ({"imitation": {"centring_weight": -1.0}}, "imitation.centring_weight"),
        ({"imitation": {"galleries_per_iteration": True}}, "imitation.galleries_per_iteration"),
        ({"imitation": {"replay_failures": 0.5, "mutant_share": 0.0}}, "imitation.replay_failures"),
        ({"imitation": {"replay_failures": 2.0}}, "imitation.replay_failures"),
        ({"imitation": {"lead_m": -0.1}}, "imitation.lead_m"),
        ({"normalize": {"gamma": "x"}}, "normalize.gamma"),
        ({"lerning_rate": 1e-4}, "lerning_rate"),  # unknown keys, at the top and in a table
        ({"eval": {"freq": 1}}, "eval.freq"),
        ({"curriculum": {"rate": 1}}, "curriculum.rate"),
        ({"eval": {"n_galleries": 0}}, "eval.n_galleries"),
        ({"algo_kwargs": {"not_a_kwarg": 1}}, "algo_kwargs.not_a_kwarg"),  # what SB3's signature lacks
        ({"algo_kwargs": {"policy_kwargs": {"bogus": 1}}}, "algo_kwargs.policy_kwargs.bogus"),
        ({"algo_kwargs": {"policy_kwargs": {"activation_fn": "swish"}}}, "algo_kwargs.policy_kwargs.activation_fn"),
        (
            {"algo_kwargs": {"policy_kwargs": {"features_extractor_class": "cnn"}}},
            "algo_kwargs.policy_kwargs.features_extractor_class",
        ),
        (
            {"algo_kwargs": {"policy_kwargs": {"features_extractor_kwargs": {"hidden": 8}}}},
            "algo_kwargs.policy_kwargs.features_extractor_kwargs",
        ),
        (
            {"algo_kwargs": {"policy_kwargs": {**STATIONS, "features_extractor_kwargs": {"hidden": 0}}}},
            "algo_kwargs.policy_kwargs.features_extractor_kwargs.hidden",
        ),
        (
            {"algo_kwargs": {"policy_kwargs": {**STATIONS, "features_extractor_kwargs": {"activation": "swish"}}}},
            "algo_kwargs.policy_kwargs.features_extractor_kwargs.activation",
        ),
        ({"algo": "sac", "imitation": {"iterations": 1}}, "imitation"),
    ],
)
def test_training_config_errors_are_config_errors_naming_the_dotted_key(overrides, key):
    with pytest.raises(ConfigError) as e:
        load_train_config(None, **overrides)
    assert e.value.key == key
    assert str(e.value).startswith(f"{key}: ")


def test_algo_kwargs_sb3_refuses_are_a_config_error_naming_algo_kwargs():
    """What the signature cannot tell (SB3's own checks) is refused when the model is built."""
    from vl_gym.lab.train import build_model
    from vl_gym.sb3 import make_vec_env

    cfg = load_train_config(None, algo_kwargs={"batch_size": 1})
    with pytest.raises(ConfigError, match="PPO refuses them") as e:
        build_model(cfg, make_vec_env("vl_gym/Gallery-v0", 2, seed=0), None)
    assert e.value.key == "algo_kwargs"


def test_an_activation_named_in_the_config_builds_that_layer():
    import torch.nn as nn

    from vl_gym.lab.train import build_model
    from vl_gym.sb3 import make_vec_env

    policy_kwargs = {"net_arch": [8], "activation_fn": "relu"}
    cfg = load_train_config(None, algo_kwargs={"n_steps": 16, "batch_size": 16, "policy_kwargs": policy_kwargs})
    net = build_model(cfg, make_vec_env("vl_gym/Gallery-v0", 1, seed=0), None).policy.mlp_extractor.policy_net
    assert [type(m) for m in net] == [nn.Linear, nn.ReLU]
    assert cfg.algo_kwargs["policy_kwargs"]["activation_fn"] == "relu"  # the config keeps the name


def test_the_station_network_reads_each_station_of_the_env_through_one_shared_net():
    import torch as th

    from vl_gym import env_spec
    from vl_gym.lab.networks import FEATURES, StationPool
    from vl_gym.lab.train import build_model
    from vl_gym.lab.train_config import EXTRACTORS
    from vl_gym.sb3 import make_vec_env

    assert tuple(FEATURES) == EXTRACTORS  # the names the config checks are the ones built

    env = {"sensing": {"stations_m": [-0.2, 0.3, 1.0]}}
    policy_kwargs = {**STATIONS, "net_arch": [8], "features_extractor_kwargs": {"hidden": 6, "layers": 2}}
    cfg = load_train_config(
        None, env=env, algo_kwargs={"n_steps": 16, "batch_size": 16, "policy_kwargs": policy_kwargs}
    )
    policy = build_model(cfg, make_vec_env("vl_gym/Gallery-v0", 1, seed=0, env_kwargs=cfg.env), None).policy
    net = policy.features_extractor
    assert isinstance(net, StationPool) and [type(m).__name__ for m in net.encoder] == ["Linear", "Tanh"] * 2
    names = [o["label"] for o in env_spec(vl_gym.build_env_config(None, **cfg.env))["observation"]]
    assert [[names[i] for i in pair] for pair in net.station_idx.tolist()] == [
        [f"wall_left@{s:+.2f}m", f"wall_right@{s:+.2f}m"] for s in (-0.2, 0.3, 1.0)
    ]
    assert net.station_m.flatten().tolist() == pytest.approx([-0.2, 0.3, 1.0])
    # Its features: the least and the most of 6 outputs over the stations, then every other reading.
    obs = th.zeros(2, len(names))
    assert net(obs).shape == (2, 12 + len(names) - 6)
    obs[1, net.station_idx[2, 0]] = 1.0  # a wall moves at the farthest station only
    assert not th.allclose(net(obs)[0, :12], net(obs)[1, :12])


def test_sweep_and_evaluation_setting_errors_name_the_key(tmp_path):
    from vl_gym.lab.evaluate import check_settings
    from vl_gym.lab.sweep import load_sweep

    (tmp_path / "base.toml").write_text("total_timesteps = 64\n")
    sweep = tmp_path / "sweep.toml"
    sweep.write_text("base = 'base.toml'\n[grid]\nseed = [0]\n[evaluate]\nn_gallery = 3\n")
    with pytest.raises(ConfigError) as e:
        load_sweep(sweep)
    assert e.value.key == "evaluate.n_gallery"
    sweep.write_text("base = 'base.toml'\n")
    with pytest.raises(ConfigError) as e:
        load_sweep(sweep)
    assert e.value.key == "grid"
    with pytest.raises(ConfigError) as e:
        check_settings(25, [0.5, 2.0], name=lambda setting: "--" + setting.replace("_", "-"))
    assert e.value.key == "--difficulties"


def test_learned_policy_normalises_as_vecnormalize_did(tmp_path):
    """LearnedPolicy normalises with VecNormalize.normalize_obs: the same predictions as the formula it replaced."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecNormalize

    from vl_gym.sb3 import make_vec_env

    cfg = TrainConfig(env={"difficulty": 0.5})
    (tmp_path / "config.json").write_text(json.dumps(asdict(cfg)))
    venv = VecNormalize(make_vec_env("vl_gym/Gallery-v0", 4, seed=0, env_kwargs=cfg.env))
    PPO("MlpPolicy", venv, seed=0, device="cpu").save(tmp_path / "model.zip")
    rng = np.random.default_rng(0)
    raw = [venv.reset()]
    for _ in range(50):  # statistics of real observations
        venv.step(rng.uniform(-1, 1, (4, 4)).astype(np.float32))
        raw.append(venv.get_original_obs())
    venv.save(str(tmp_path / "vecnormalize.pkl"))
    pol = LearnedPolicy(tmp_path / "model.zip")
    obs = np.concatenate([venv.get_original_obs(), 3 * np.concatenate(raw[::10])]).astype(np.float32)
    rms = venv.obs_rms
    old = np.clip((obs - rms.mean) / np.sqrt(rms.var + venv.epsilon), -venv.clip_obs, venv.clip_obs).astype(np.float32)
    assert not np.allclose(old, obs) and (np.abs(old) == venv.clip_obs).any()  # not the identity, and some clip
    np.testing.assert_array_equal(pol.vec_normalize.normalize_obs(obs), old)
    np.testing.assert_array_equal(pol.predict(obs)[0], pol.model.predict(old, deterministic=True)[0])


def _scores(model, norm, n: int = 32) -> tuple[float, float]:
    """(mean return, success rate) of ``model``'s deterministic actions on observations normalised by
    ``norm``, one episode on each of ``n`` held-out galleries at difficulty 0.5."""
    from vl_gym.sb3 import GallerySB3VecEnv

    env = GallerySB3VecEnv(n, fixed_seed=HELD_OUT_SEED, difficulty=0.5)
    obs, ret, success, done = env.reset(), np.zeros(n), np.zeros(n), np.zeros(n, bool)
    while not done.all():
        act, _ = model.predict(norm.normalize_obs(obs), deterministic=True)
        obs, rewards, dones, infos = env.step(act)
        ret += np.where(done, 0.0, rewards)
        for i in np.flatnonzero(dones & ~done):
            success[i] = infos[i]["is_success"]
        done |= dones
    return float(ret.mean()), float(success.mean())


@pytest.mark.slow
def test_ppo_learns_on_native_vec_env():
    """32k steps of PPO (seconds) on the native VecEnv, normalised as vl_gym.lab.train does, clearly beat the
    untrained policy on held-out galleries. Difficulty 0.5, because at 0 the untrained policy (straight
    ahead at 0.2 m/s) often passes already. When written: return 25 -> 57 and success 0.16 -> 0.44 (seeds
    1-5 gained 17-39 and 0.16-0.34); with learning_rate=0 the scores end at 30 and 0.22, and this fails."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.logger import Logger
    from stable_baselines3.common.vec_env import VecNormalize

    from vl_gym.sb3 import make_vec_env

    env = VecNormalize(make_vec_env("vl_gym/Gallery-v0", 8, seed=0, env_kwargs={"difficulty": 0.5}))
    model = PPO("MlpPolicy", env, n_steps=128, batch_size=256, n_epochs=5, seed=0, device="cpu")
    model.set_logger(Logger(None, []))  # no folder left in the temp dir
    ret0, success0 = _scores(model, env)
    model.learn(total_timesteps=32_768)
    ret, success = _scores(model, env)
    assert ret > ret0 + 15 and success > success0 + 0.15, (ret0, ret, success0, success)


@pytest.mark.slow
def test_sac_config_trains(tmp_path):
    cfg = load_train_config(
        "configs/train/sac_gallery.toml", name="sac", runs_dir=str(tmp_path), total_timesteps=600, num_envs=2
    )
    cfg.algo_kwargs.update(learning_starts=100, batch_size=32, buffer_size=1000)
    cfg.eval.freq_steps, cfg.eval.n_galleries = 10_000, 2
    run = train(cfg, progress=False)
    pol = LearnedPolicy(run / "model.zip")
    assert pol.predict(np.zeros(pol.model.observation_space.shape, np.float32))[0].shape == (4,)
