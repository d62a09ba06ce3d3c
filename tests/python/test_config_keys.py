"""Every key the shipped configs list, at every depth, given a value of the wrong type, is
refused naming its full dotted key: through the constructors, ``reset(options)`` and
``set_gallery`` alike. The keys are read from the files, not listed here."""

from __future__ import annotations

import copy
from pathlib import Path

import pytest

import vl_gym
from vl_gym.config import read_config_file

CONFIGS = Path(__file__).resolve().parents[2] / "configs"
ENV = read_config_file(CONFIGS / "envs" / "default.toml")
SCENARIOS = {p.stem: read_config_file(p) for p in sorted((CONFIGS / "scenarios").glob("*.toml"))}


def wrong(value):
    """A value of another type than ``value``'s."""
    return 7 if isinstance(value, str) else "wrong"


def paths(value, path=()):
    """Every key and list element below ``value``, as paths of keys and indices."""
    items = value.items() if isinstance(value, dict) else enumerate(value) if isinstance(value, list) else ()
    for k, v in items:
        yield (*path, k)
        yield from paths(v, (*path, k))


def dotted(path) -> str:
    return "".join(f"[{k}]" if isinstance(k, int) else f".{k}" for k in path).lstrip(".")


def with_wrong(config: dict, path) -> dict:
    out = copy.deepcopy(config)
    *parents, last = path
    table = out
    for k in parents:
        table = table[k]
    table[last] = wrong(table[last])
    return out


ENV_PATHS = list(paths(ENV))
GALLERY_PATHS = [p[1:] for p in ENV_PATHS if p[0] == "gallery" and len(p) > 1]
SCENARIO_PATHS = [(name, p) for name, cfg in SCENARIOS.items() for p in paths(cfg)]


def test_the_files_list_many_keys():
    # A guard against the walk silently covering nothing.
    assert len(ENV_PATHS) >= 80 and len(GALLERY_PATHS) >= 15 and len(SCENARIO_PATHS) >= 100


def refused_key(make) -> str:
    with pytest.raises(vl_gym.ConfigError) as e:
        make()
    return e.value.key


@pytest.mark.parametrize("path", ENV_PATHS, ids=dotted)
def test_env_keys(path):
    cfg = with_wrong(ENV, path)
    assert refused_key(lambda: vl_gym.GalleryEnv(config=cfg)) == dotted(path)
    assert refused_key(lambda: vl_gym.GalleryVectorEnv(2, config=cfg)) == dotted(path)


@pytest.mark.parametrize("path", GALLERY_PATHS, ids=dotted)
def test_gallery_keys_in_reset_options_and_set_gallery(path, gallery_envs):
    env, vec = gallery_envs
    gallery = with_wrong(ENV["gallery"], path)
    key = dotted(("gallery", *path))
    assert refused_key(lambda: env.reset(seed=0, options={"gallery": gallery})) == key
    assert refused_key(lambda: vec.reset(seed=0, options={"gallery": gallery})) == key
    assert refused_key(lambda: vec.set_gallery(gallery)) == key


@pytest.fixture(scope="module")
def gallery_envs():
    env, vec = vl_gym.GalleryEnv(), vl_gym.GalleryVectorEnv(2)
    yield env, vec
    env.close()
    vec.close()


@pytest.mark.parametrize(("name", "path"), SCENARIO_PATHS, ids=lambda x: x if isinstance(x, str) else dotted(x))
def test_scenario_keys(name, path):
    cfg = with_wrong(SCENARIOS[name], path)
    assert refused_key(lambda: vl_gym.load_scenario(cfg)) == dotted(path)
