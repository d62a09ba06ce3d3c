"""The default run is named for what trains it (DAgger): its old name gives an error that says
the new one, wherever a user may still type it."""

import pytest

import vl_gym
from vl_gym.config import ConfigError
from vl_gym.lab.evaluate import LearnedPolicy
from vl_gym.lab.train_config import load_train_config


def test_the_old_config_name_says_the_new_one():
    with pytest.raises(
        ConfigError, match="'ppo_gallery' was renamed 'dagger_gallery', try 'configs/train/dagger_gallery.toml'"
    ):
        load_train_config("configs/train/ppo_gallery.toml")
    with pytest.raises(ConfigError, match="try 'configs/train/dagger_gallery_nominal.toml'"):
        load_train_config("configs/train/ppo_gallery_nominal.toml")


def test_the_old_run_and_pretrained_names_say_the_new_ones():
    with pytest.raises(ConfigError, match="--model: .*try 'runs/dagger_gallery/model.zip'"):
        LearnedPolicy("runs/ppo_gallery/model.zip")
    with pytest.raises(ConfigError, match="renamed 'dagger_gallery'"):
        vl_gym.load_pretrained("ppo_gallery")
    with pytest.raises(ConfigError, match="no such file 'runs/nothing/model.zip'$"):
        LearnedPolicy("runs/nothing/model.zip")


def test_the_default_names_are_the_new_ones():
    assert load_train_config("configs/train/dagger_gallery.toml").name == "dagger_gallery"
    assert vl_gym.load_pretrained().provenance["name"] == "dagger_gallery"
