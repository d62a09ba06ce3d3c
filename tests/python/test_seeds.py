"""Independent random streams per run seed and purpose (vl_gym.lab.seeds), as the training
run's envs use them."""

import json

import numpy as np
import pytest

from vl_gym import ConfigError
from vl_gym.lab.evaluate import EVAL_SEED
from vl_gym.lab.seeds import PURPOSES, STREAM_BASE, describe, stream_seeds
from vl_gym.lab.train_config import HELD_OUT_SEED, load_train_config
from vl_gym.sb3 import GallerySB3VecEnv, make_vec_env


def test_streams_of_training_seeds_share_no_seed_and_no_evaluation_seed():
    train = [stream_seeds(s, 64, "train") for s in (0, 1, 2)]
    flat = [x for seeds in train for x in seeds]
    assert len(set(flat)) == 3 * 64  # seed + i would give 66 distinct seeds here
    # Every derived seed lies above every fixed one: vl-gym evaluate's (EVAL_SEED up, 10_000 per
    # stratum), the tests' held-out galleries, and a run's own seed + i.
    assert min(flat) >= STREAM_BASE > EVAL_SEED + 10**9
    assert not set(flat) & set(range(EVAL_SEED, EVAL_SEED + 200_000))
    # The periodic evaluation's and an adversary's streams, even from the same seeds, are others.
    others = [stream_seeds(s, 64, p) for p in ("eval", "adversarial") for s in (0, 1, 2, HELD_OUT_SEED)]
    assert not set(flat) & {x for seeds in others for x in seeds}
    assert len({x for seeds in others for x in seeds}) == 8 * 64
    assert all(x < 2**63 for x in flat)  # 63 bits: fits a signed 64-bit integer


def test_stream_seeds_follow_the_documented_derivation():
    for purpose in PURPOSES:
        p = PURPOSES.index(purpose)
        children = np.random.SeedSequence(5, spawn_key=(p,)).spawn(4)
        low = [int(c.generate_state(1, np.uint64)[0]) % 2**60 for c in children]
        assert stream_seeds(5, 4, purpose) == [2**62 + p * 2**60 + x for x in low]
    # Env i's seed depends on the run seed, the purpose and i, not on how many envs there are.
    assert stream_seeds(5, 64)[:8] == stream_seeds(5, 8)
    assert stream_seeds(np.int64(5), 3) == stream_seeds(5, 3)
    assert "SeedSequence(seed, spawn_key=(0,)).spawn(num_envs)" in describe("seed", "num_envs")


@pytest.mark.parametrize(
    "args, key",
    [
        ((-1, 4, "train"), "seed"),
        ((1.5, 4, "train"), "seed"),
        ((True, 4, "train"), "seed"),
        ((0, 0, "train"), "n"),
        ((0, 4.0, "train"), "n"),
        ((0, 4, "training"), "purpose"),
    ],
)
def test_bad_stream_arguments_name_the_argument(args, key):
    with pytest.raises(ConfigError, match=f"^{key}: ") as e:
        stream_seeds(*args)
    assert e.value.key == key


def test_eval_seed_may_be_the_run_seed():
    # Periodic evaluation's streams are the "eval" purpose's, whatever its seed.
    assert load_train_config(None, seed=3, eval={"seed": 3}).eval.seed == 3


def test_seed_list_and_fixed_seed_list_on_the_sb3_env():
    seeds = stream_seeds(0, 3)
    a = make_vec_env("vl_gym/Gallery-v0", 3, seed=seeds)
    b = GallerySB3VecEnv(1)
    a.reset()
    for i, s in enumerate(seeds):
        b.seed(s)  # an int: SB3's convention, env 0 gets s
        b.reset()
        assert a.course(i) == b.course(0)
    assert a.seed(7) == [7, 8, 9]  # SB3's seed + i, unchanged
    with pytest.raises(ValueError, match="expected num_envs=3"):
        a.seed([1, 2])
    fixed = GallerySB3VecEnv(3, fixed_seed=seeds)
    fixed.reset()
    first = [fixed.course(i) for i in range(3)]
    fixed.reset()
    assert [fixed.course(i) for i in range(3)] == first == [a.course(i) for i in range(3)]
    with pytest.raises(ValueError, match=r"seed\[1\]"):
        GallerySB3VecEnv(3, fixed_seed=[0, -1, 2])


def _run_config(seed: int, **kw):
    cfg = load_train_config(
        "configs/train/dagger_gallery.toml",
        seed=seed,
        num_envs=6,
        num_threads=1,
        total_timesteps=1024,
        imitation={"iterations": 0},
        **kw,
    )
    cfg.algo_kwargs.update(n_steps=16, batch_size=32, n_epochs=1, policy_kwargs={"net_arch": [8]})
    cfg.eval.n_galleries = 3
    return cfg


def _first_galleries(cfg, build: bool = False):
    """The first gallery of each training env as ``make_envs`` builds them (and, with ``build``,
    after SB3 built the model, which reseeds the env with the run's seed), with the first observations."""
    from vl_gym.lab.train import build_model
    from vl_gym.lab.train_envs import make_envs

    train_env, eval_env, _ = make_envs(cfg, None)
    if build:
        build_model(cfg, train_env, None)
    train_env.reset()
    core = train_env.unwrapped
    return [json.dumps(core.course(i)) for i in range(core.num_envs)], train_env.get_original_obs(), eval_env


def test_training_seeds_fly_different_galleries_and_the_same_seed_the_same():
    a, obs_a, _ = _first_galleries(_run_config(0))
    b, obs_b, _ = _first_galleries(_run_config(1))
    assert all(x != y for x, y in zip(a, b))  # env by env
    assert not set(a) & set(b)  # nor any shifted by an index, as seed + i would
    again, obs_again, _ = _first_galleries(_run_config(0))
    assert again == a
    np.testing.assert_array_equal(obs_again, obs_a)
    assert not np.array_equal(obs_a, obs_b)


def test_sb3_seeding_the_model_keeps_the_run_streams():
    """SB3 calls env.seed(run seed) when it builds a model; the envs must keep the derived
    streams, not fall back to seed + i."""
    cfg = _run_config(0)
    built, _, _ = _first_galleries(cfg, build=True)
    assert built == _first_galleries(cfg)[0]
    derived = make_vec_env("vl_gym/Gallery-v0", 6, seed=stream_seeds(0, 6), env_kwargs=cfg.env)
    derived.reset()
    assert built == [json.dumps(derived.course(i)) for i in range(6)]
    plain = make_vec_env("vl_gym/Gallery-v0", 6, seed=0, env_kwargs=cfg.env)  # what SB3's seed + i would fly
    plain.reset()
    assert not set(built) & {json.dumps(plain.course(i)) for i in range(6)}


def test_periodic_evaluation_galleries_are_fixed_and_not_training_ones():
    from stable_baselines3.common.vec_env import sync_envs_normalization

    from vl_gym.lab.train_envs import make_envs

    cfg = _run_config(0, eval={"seed": 0})  # the same seed as training: still other streams
    train, _, eval_env = _first_galleries(cfg)
    sync_envs_normalization(*make_envs(cfg, None)[:2])  # as EvalCallback does: both wrapped alike
    core = eval_env.unwrapped
    eval_env.reset()
    first = [json.dumps(core.course(i)) for i in range(3)]
    eval_env.reset()
    assert [json.dumps(core.course(i)) for i in range(3)] == first  # the same galleries at every evaluation
    ref = make_vec_env("vl_gym/Gallery-v0", 3, seed=stream_seeds(0, 3, "eval"), env_kwargs=cfg.env)
    ref.reset()
    assert first == [json.dumps(ref.course(i)) for i in range(3)]
    assert not set(first) & set(train)


def test_the_run_record_of_its_streams():
    from vl_gym.lab.train_envs import streams

    rec = streams(_run_config(4, eval={"seed": 9}))
    assert rec["train"] == stream_seeds(4, 6, "train") and rec["eval"] == stream_seeds(9, 3, "eval")
    assert rec["note"].startswith("training galleries: SeedSequence(4, spawn_key=(0,)).spawn(6), 63-bit seeds")
    assert "periodic evaluation galleries: SeedSequence(9, spawn_key=(1,)).spawn(3)" in rec["note"]
    json.dumps(rec)  # as the run writes it
