"""Every argument the core does not see is checked by the facades, as a ``ConfigError`` naming the
argument, and a refused call changes nothing."""

from __future__ import annotations

import math

import numpy as np
import pytest

import vl_gym
from vl_gym.sb3 import GallerySB3VecEnv

CASES = {
    "options": [
        lambda: vl_gym.GalleryEnv().reset(options=[1]),
        lambda: vl_gym.GalleryEnv().reset(options=3),
        lambda: vl_gym.GalleryVectorEnv(2).reset(options=[("gallery", "paper")]),
        lambda: vl_gym.GalleryEnv().reset(options={"galery": "paper"}),
    ],
    "seed": [
        lambda: vl_gym.GalleryEnv(seed=-1),
        lambda: vl_gym.GalleryEnv(seed=2**64),
        lambda: vl_gym.GalleryEnv(seed="7"),
        lambda: vl_gym.GalleryEnv().reset(seed=1.5),
    ],
    "config": [lambda: vl_gym.GalleryEnv(config=5), lambda: vl_gym.GalleryVectorEnv(2, config=[1])],
    "index": [
        lambda: vl_gym.GalleryVectorEnv(2).course(-1),
        lambda: vl_gym.GalleryVectorEnv(2).state(2),
        lambda: vl_gym.GalleryVectorEnv(2).course(True),
    ],
    "dt": [lambda: vl_gym.env_spec({"dt": math.nan})],
    "num_envs": [
        lambda: vl_gym.GalleryVectorEnv(True),
        lambda: vl_gym.GalleryVectorEnv(2.0),
        lambda: vl_gym.GalleryVectorEnv(2**64),
        lambda: GallerySB3VecEnv(0),
        lambda: GallerySB3VecEnv(np.int64(-3)),
    ],
    "num_threads": [lambda: vl_gym.GalleryVectorEnv(2, num_threads=2**64), lambda: GallerySB3VecEnv(2, num_threads=-1)],
    "fixed_seed": [lambda: GallerySB3VecEnv(2, fixed_seed="7")],
}


@pytest.mark.parametrize(("key", "make"), [(k, m) for k, ms in CASES.items() for m in ms])
def test_bad_arguments_are_config_errors_naming_the_argument(key, make):
    with pytest.raises(vl_gym.ConfigError) as e:
        make()
    assert e.value.key == key, e.value


def test_a_refused_reset_leaves_the_env_as_it_was():
    env, twin = vl_gym.GalleryEnv(), vl_gym.GalleryEnv()
    env.reset(seed=3)
    twin.reset(seed=3)
    for options in ([1], 3, {"galery": 1}, {"gallery": {"kind": "random", "difficulty": "hard"}}):
        with pytest.raises(vl_gym.ConfigError):
            env.reset(options=options)
    a = env.action_space.sample()
    assert np.array_equal(env.step(a)[0], twin.step(a)[0])
