"""Contracts against the reference implementations, checked step for step.

- Gymnasium: ``GalleryVectorEnv`` against ``SyncVectorEnv`` over ``GalleryEnv`` (all three
  autoreset modes, partial resets, errors, spaces), bare and under Gymnasium's vector wrappers.
- stable-baselines3: ``GallerySB3VecEnv`` against ``DummyVecEnv`` over ``GalleryEnv``, bare and
  under SB3's ``VecEnv`` wrappers, and the ``VecEnv`` attribute/method protocol.

Short random courses (2-2.5 m at difficulty 1) with a 40-step limit make episodes end often
and at different times: by success or collision (terminated) and by the limit (truncated).
``test_envs.py::test_matches_sync_vector_env_step_for_step`` covers the long default courses.
"""

from __future__ import annotations

import functools
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode, SyncVectorEnv
from gymnasium.vector.utils import batch_space
from gymnasium.wrappers import vector as vw

import vl_gym
import vl_gym.sb3

N = 4
# Short courses of the mixture without pillars (too short to hold one): the galleries these contracts were drawn on.
COURSE = {"kind": "random", "length_m": [2.0, 2.5], "difficulty": 1.0, "families": {"pillars": 0.0}}
ENV_KW: dict[str, Any] = {"gallery": COURSE, "max_episode_steps": 40}
MODES = [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP, AutoresetMode.DISABLED]
MODE_IDS = [m.name for m in MODES]


# --- helpers -------------------------------------------------------------------------------


def make_single(**kw) -> vl_gym.GalleryEnv:
    return vl_gym.GalleryEnv(**{**ENV_KW, **kw})


def make_ours(mode=AutoresetMode.NEXT_STEP, n: int = N, **kw) -> vl_gym.GalleryVectorEnv:
    return vl_gym.GalleryVectorEnv(n, autoreset_mode=mode, **{**ENV_KW, **kw})


def make_sync(mode=AutoresetMode.NEXT_STEP, n: int = N, cls=SyncVectorEnv, copy: bool = True, **kw) -> SyncVectorEnv:
    return cls([functools.partial(make_single, **kw) for _ in range(n)], autoreset_mode=mode, copy=copy)


class SyncKeepingOptions(SyncVectorEnv):
    """SyncVectorEnv that leaves the caller's ``options`` dict alone. SyncVectorEnv pops
    ``reset_mask`` from it, so a vector wrapper reading the mask after ``super().reset``
    (RecordEpisodeStatistics) never sees it and resets every row's statistics; ours copies the
    options, as the wrappers expect."""

    def reset(self, *, seed=None, options=None):
        return super().reset(seed=seed, options=None if options is None else dict(options))


def random_actions(rng: np.random.Generator, n: int = N, spread: float = 1.0) -> np.ndarray:
    """Uniform in [-spread, spread], forward speed in [0, spread] so courses end soon."""
    a = rng.uniform(-spread, spread, (n, 4))
    a[:, 0] = rng.uniform(0.0, spread, n)
    return a.astype(np.float32)


def assert_same(a: Any, b: Any, path: str = "out") -> None:
    """``a == b`` exactly, into dicts, tuples, lists and object arrays; arrays also in dtype
    and shape. The failure names the first differing entry."""
    if isinstance(a, dict) or isinstance(b, dict):
        assert isinstance(a, dict) and isinstance(b, dict), f"{path}: {type(a).__name__} vs {type(b).__name__}"
        assert a.keys() == b.keys(), f"{path}: keys differ: {sorted(set(a) ^ set(b))}"
        for k in a:
            assert_same(a[k], b[k], f"{path}[{k!r}]")
    elif isinstance(a, (tuple, list)) or isinstance(b, (tuple, list)):
        assert isinstance(b, (tuple, list)) and isinstance(a, (tuple, list)), f"{path}: {type(a)} vs {type(b)}"
        assert len(a) == len(b), f"{path}: length {len(a)} vs {len(b)}"
        for i, (x, y) in enumerate(zip(a, b)):
            assert_same(x, y, f"{path}[{i}]")
    elif isinstance(a, np.ndarray) and a.dtype == object:
        assert isinstance(b, np.ndarray) and b.dtype == object and a.shape == b.shape, f"{path}: {b!r}"
        for i, (x, y) in enumerate(zip(a, b)):
            assert_same(x, y, f"{path}[{i}]")
    elif isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        assert isinstance(a, np.ndarray) and isinstance(b, np.ndarray), f"{path}: {type(a)} vs {type(b)}"
        assert a.dtype == b.dtype, f"{path}: dtype {a.dtype} vs {b.dtype}"
        np.testing.assert_array_equal(a, b, err_msg=path, strict=True)
    else:
        assert a == b or (a != a and b != b), f"{path}: {a!r} != {b!r}"


def without(data: Any, key: str) -> Any:
    """``data`` with every dict entry named ``key`` dropped (wall-clock times)."""
    if isinstance(data, dict):
        return {k: without(v, key) for k, v in data.items() if k != key}
    if isinstance(data, (tuple, list)):
        return type(data)(without(v, key) for v in data)
    return data


def drive(
    a, b, *, steps: int, seed=11, rng_seed: int = 0, spread: float = 1.0, partial_resets: float = 0.0, compare=None
):
    """Steps vector envs ``a`` and ``b`` with the same seeds and actions, asserting equal
    outputs. Ended rows are reset through ``reset_mask`` in DISABLED mode; with
    ``partial_resets`` (a per-step probability) random rows are too, in every mode, and half
    the time the rows just ended, with new seeds or None. Returns (step, row,
    "terminated" | "truncated") for every episode end."""
    compare = compare or assert_same
    rng = np.random.default_rng(rng_seed)
    n, mode = a.num_envs, a.metadata["autoreset_mode"]
    compare(a.reset(seed=seed), b.reset(seed=seed), "reset")
    ends = []
    for t in range(steps):
        act = random_actions(rng, n, spread)
        out = a.step(act)
        compare(out, b.step(act), f"step {t}")
        term, trunc = out[2], out[3]
        ends += [(t, int(i), "terminated" if term[i] else "truncated") for i in np.flatnonzero(term | trunc)]
        done = term | trunc
        mask = done.copy() if mode == AutoresetMode.DISABLED else np.zeros(n, bool)
        if partial_resets and rng.random() < partial_resets:
            mask |= rng.random(n) < 0.5
        if partial_resets and done.any() and rng.random() < 0.5:
            mask |= done  # rows just ended: a NEXT_STEP autoreset pending, a SAME_STEP one just made
        if mask.any():
            seeds = [None if rng.random() < 0.3 else int(rng.integers(10_000)) for _ in range(n)]
            ra = a.reset(seed=seeds, options={"reset_mask": mask.copy()})
            compare(ra, b.reset(seed=seeds, options={"reset_mask": mask.copy()}), f"masked reset after step {t}")
    return ends


def assert_varied_ends(ends, min_times: int = 5) -> None:
    """Episodes ended at several different steps, both by termination and by truncation."""
    assert len({t for t, _, _ in ends}) >= min_times, f"episodes must end at different times: {ends}"
    assert {k for _, _, k in ends} == {"terminated", "truncated"}, f"need both kinds of end: {ends}"


# --- 1a. GalleryVectorEnv against SyncVectorEnv -------------------------------------------


@pytest.mark.parametrize("mode", MODES, ids=MODE_IDS)
def test_equals_sync_vector_env_with_random_partial_resets(mode):
    """Vector-env equivalence: the same seeds and random actions give SyncVectorEnv's outputs
    exactly (obs, rewards, flags, every info entry and mask, final_obs/final_info), over many
    short episodes ending at different times, with random partial resets in every mode."""
    ours, sync = make_ours(mode, 5), make_sync(mode, 5)
    ends = drive(ours, sync, steps=200, partial_resets=0.05)
    assert_varied_ends(ends)


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP], ids=["NEXT_STEP", "SAME_STEP"])
def test_a_gallery_pool_equals_sync_vector_env(mode):
    """A pool built once (by the vector env for all its rows, by each single env for itself)
    draws the same gallery for the same seed: outputs equal SyncVectorEnv's exactly."""
    random = {k: v for k, v in COURSE.items() if k != "kind"}
    pool = {"gallery": {"kind": "pool", "size": 6, "seed": 5, "random": random}}
    ours, sync = make_ours(mode, 5, **pool), make_sync(mode, 5, **pool)
    ends = drive(ours, sync, steps=200, partial_resets=0.05)
    assert_varied_ends(ends)
    assert len({ours.course(i)["exit_s"] for i in range(5)} | {sync.envs[0].course["exit_s"]}) <= 6


@pytest.mark.parametrize("mode", MODES, ids=MODE_IDS)
def test_observations_lie_in_the_observation_space(mode):
    """Every reset and step observation (and final_obs) is in ``observation_space``."""
    v = make_ours(mode)
    rng = np.random.default_rng(3)
    obs, _ = v.reset(seed=0)
    assert v.observation_space.contains(obs)
    for _ in range(100):
        obs, _, term, trunc, info = v.step(random_actions(rng, spread=1.0))
        assert v.observation_space.contains(obs)
        for i in np.flatnonzero(info.get("_final_obs", [])):
            assert v.single_observation_space.contains(info["final_obs"][i])
        if mode == AutoresetMode.DISABLED and (term | trunc).any():
            obs, _ = v.reset(options={"reset_mask": term | trunc})
            assert v.observation_space.contains(obs)


@pytest.mark.parametrize("mode", MODES, ids=MODE_IDS)
def test_partial_reset_rows_start_as_fresh_resets(mode):
    """``reset(seed=seeds, options={"reset_mask": m})``: rows under m start exactly as a fresh
    GalleryEnv reset with their seed (obs, info, and the steps after); the other rows keep
    their episode, their info reads 0 and their ``_key`` masks are False."""
    v = make_ours(mode)
    kept = [make_single() for _ in range(N)]  # twins of the rows that are not reset
    v.reset(seed=20)
    for i, e in enumerate(kept):
        e.reset(seed=20 + i)
    gentle = np.zeros((N, 4), np.float32)  # 0.2 m/s straight on: no episode ends in 16 steps
    for _ in range(6):
        before, _, term, trunc, _ = v.step(gentle)
        assert not (term | trunc).any()
        for e in kept:
            e.step(gentle[0])
    mask = np.array([True, False, True, False])
    seeds = [100, 101, 102, 103]
    obs, info = v.reset(seed=seeds, options={"reset_mask": mask})
    fresh = {i: make_single() for i in np.flatnonzero(mask)}
    for i in range(N):
        if mask[i]:
            o, inf = fresh[i].reset(seed=seeds[i])
            np.testing.assert_array_equal(obs[i], o, err_msg=f"row {i}")
            assert {k: info[k][i].item() for k in [*vl_gym.INFO_KEYS, "is_success"]} == inf, f"row {i}"
        else:
            np.testing.assert_array_equal(obs[i], before[i], err_msg=f"row {i} must be untouched")
            assert all(info[k][i] == 0 for k in vl_gym.INFO_KEYS), f"row {i}"
    assert all(info[f"_{k}"].tolist() == mask.tolist() for k in vl_gym.INFO_KEYS)
    for t in range(10):
        obs, rew, term, trunc, _ = v.step(gentle)
        assert not (term | trunc).any()
        for i in range(N):
            o, r, *_ = (fresh[i] if mask[i] else kept[i]).step(gentle[i])
            np.testing.assert_array_equal(obs[i], o, err_msg=f"step {t} row {i}")
            assert rew[i] == r


BAD_MASKS = {
    "list": [True] * N,
    "too short": np.ones(N - 1, bool),
    "too long": np.ones(N + 1, bool),
    "2-d": np.ones((N, 1), bool),
    "0-d": np.array(True),
    "int dtype": np.ones(N, np.int64),
    "float dtype": np.ones(N, np.float64),
    "int dtype and wrong shape": np.ones(N + 1, np.int64),
    "all False": np.zeros(N, bool),
}


@pytest.mark.parametrize("bad", list(BAD_MASKS.values()), ids=list(BAD_MASKS))
def test_bad_reset_mask_raises_as_sync_and_changes_nothing(bad):
    """A bad ``reset_mask`` (type, shape, dtype, no True) raises the exception type
    SyncVectorEnv raises, with a message naming reset_mask; no row is reset."""
    ours, sync = make_ours(), make_sync()
    drive(ours, sync, steps=3)
    with pytest.raises(Exception) as want:
        sync.reset(seed=99, options={"reset_mask": bad})
    with pytest.raises(Exception) as got:
        ours.reset(seed=99, options={"reset_mask": bad})
    assert type(got.value) is type(want.value), f"{got.value!r} vs SyncVectorEnv's {want.value!r}"
    assert "reset_mask" in str(got.value)
    rng = np.random.default_rng(5)
    for t in range(5):
        act = random_actions(rng)
        assert_same(ours.step(act), sync.step(act), f"step {t} after the error")


BAD_ACTIONS = {
    "python float": 0.5,
    "numpy scalar": np.float32(0.5),
    "0-d array": np.array(0.5, np.float32),
    "one row short": np.zeros((N - 1, 4), np.float32),
    "one row long": np.zeros((N + 1, 4), np.float32),
    "rows too narrow": np.zeros((N, 3), np.float32),
    "flat": np.zeros(N * 4, np.float32),
    "int dtype": np.zeros((N, 4), np.int64),
}


@pytest.mark.parametrize("bad", list(BAD_ACTIONS.values()), ids=list(BAD_ACTIONS))
def test_bad_action_batch_raises_as_sync_and_changes_nothing(bad):
    """An action batch SyncVectorEnv cannot step raises the same exception type here (a scalar
    is a TypeError, a wrong batch size or row a ValueError), before any sub-env is stepped."""
    with pytest.raises(Exception) as want:
        s = make_sync()
        s.reset(seed=0)
        s.step(bad)
    ours, twin = make_ours(), make_ours()
    ours.reset(seed=0)
    twin.reset(seed=0)
    with pytest.raises(type(want.value)) as got:
        ours.step(bad)
    assert type(got.value) is type(want.value), f"{got.value!r} vs SyncVectorEnv's {want.value!r}"
    act = np.full((N, 4), 0.25, np.float32)
    assert_same(ours.step(act), twin.step(act), "step after the error")


@pytest.mark.parametrize(
    "convert",
    [
        lambda a: a.astype(np.float64),
        lambda a: a.tolist(),
        lambda a: np.asfortranarray(a),
        lambda a: np.repeat(a, 2, axis=1)[:, ::2],
    ],
    ids=["float64", "nested list", "Fortran order", "strided view"],
)
def test_action_batches_sync_accepts_are_accepted(convert):
    """Action batches SyncVectorEnv takes (float64, nested lists, any memory layout) step
    exactly as the float32 batch does in SyncVectorEnv."""
    ours, sync = make_ours(), make_sync()
    assert_same(ours.reset(seed=4), sync.reset(seed=4))
    rng = np.random.default_rng(6)
    for t in range(5):
        act = convert(random_actions(rng))
        assert_same(ours.step(act), sync.step(act), f"step {t}")


@pytest.mark.parametrize("mode", MODES, ids=MODE_IDS)
@pytest.mark.parametrize("spelling", ["enum", "value", "lower-case name"])
def test_spaces_metadata_and_lifecycle(mode, spelling):
    """Spaces are the single env's and their batches (as SyncVectorEnv's);
    ``metadata["autoreset_mode"]`` is the AutoresetMode however it was spelt; num_envs,
    render_mode; close() is idempotent."""
    given = {"enum": mode, "value": mode.value, "lower-case name": mode.name.lower()}[spelling]
    ours, sync, single = vl_gym.GalleryVectorEnv(3, autoreset_mode=given, **ENV_KW), make_sync(mode, 3), make_single()
    assert ours.num_envs == sync.num_envs == 3
    assert ours.single_observation_space == sync.single_observation_space == single.observation_space
    assert ours.single_action_space == sync.single_action_space == single.action_space
    assert ours.observation_space == sync.observation_space == batch_space(single.observation_space, 3)
    assert ours.action_space == sync.action_space == batch_space(single.action_space, 3)
    assert ours.metadata["autoreset_mode"] is sync.metadata["autoreset_mode"] is mode
    assert ours.render_mode is sync.render_mode is None
    assert ours.unwrapped is ours
    ours.close()
    ours.close()
    assert ours.closed


def test_render_frames_equal_sync_vector_env():
    """``render_mode="rgb_array"``: render() is SyncVectorEnv's tuple of per-sub-env frames."""
    ours, sync = make_ours(render_mode="rgb_array"), make_sync(render_mode="rgb_array")
    assert ours.render_mode == sync.render_mode == "rgb_array"
    drive(ours, sync, steps=8)
    frames = ours.render()
    assert isinstance(frames, tuple)
    assert_same(frames, sync.render(), "render")


def test_copy_false_returns_the_buffer_as_sync_vector_env():
    """``copy=False``: every call returns the same observation buffer, overwritten in place,
    holding SyncVectorEnv's values when read."""
    ours, sync = make_ours(copy=False), make_sync(copy=False)
    o1, _ = ours.reset(seed=2)
    s1, _ = sync.reset(seed=2)
    assert_same(o1, s1)
    rng = np.random.default_rng(2)
    for t in range(20):
        act = random_actions(rng)
        o, s = ours.step(act)[0], sync.step(act)[0]
        assert o is o1 and s is s1
        assert_same(o, s, f"step {t}")


@pytest.mark.parametrize("name", ["call", "get_attr", "set_attr"])
def test_call_get_attr_set_attr_as_sync_if_implemented(name):
    """``call``/``get_attr``/``set_attr`` are optional in a Gymnasium VectorEnv (no vector
    wrapper uses them); where ours has them they answer as SyncVectorEnv's."""
    ours, sync = make_ours(), make_sync()
    if not hasattr(ours, name):
        pytest.skip(f"GalleryVectorEnv has no {name}() (optional in Gymnasium's VectorEnv)")
    ours.reset(seed=0)
    sync.reset(seed=0)
    if name == "call":
        assert_same(ours.call("half_span", 1.0), sync.call("half_span", 1.0))
    elif name == "get_attr":
        assert ours.get_attr("observation_space") == sync.get_attr("observation_space")
    else:
        ours.set_attr("tag", list(range(N)))
        sync.set_attr("tag", list(range(N)))
        assert ours.get_attr("tag") == sync.get_attr("tag")


# --- 1b. Gymnasium's vector wrappers over ours and over SyncVectorEnv -----------------------

WRAPPERS = {
    # name: (wrap, action spread, wrapper state to compare at the end)
    "ClipAction": (vw.ClipAction, 2.0, None),
    "RescaleAction": (lambda e: vw.RescaleAction(e, np.float32(-2.0), np.float32(2.0)), 2.0, None),
    "ClipReward": (lambda e: vw.ClipReward(e, -0.5, 0.2), 1.0, None),
    "NormalizeObservation": (vw.NormalizeObservation, 1.0, lambda w: (w.obs_rms.mean, w.obs_rms.var, w.obs_rms.count)),
    "NormalizeReward": (
        lambda e: vw.NormalizeReward(e, gamma=0.9),
        1.0,
        lambda w: (w.return_rms.mean, w.return_rms.var, w.accumulated_reward),
    ),
    "TransformObservation": (lambda e: vw.TransformObservation(e, lambda o: 2.0 * o - 1.0), 1.0, None),
    "TransformReward": (lambda e: vw.TransformReward(e, np.tanh), 1.0, None),
    "RecordEpisodeStatistics": (
        vw.RecordEpisodeStatistics,
        1.0,
        lambda w: (list(w.return_queue), list(w.length_queue), w.episode_count, w.episode_returns),
    ),
    "DictInfoToList": (vw.DictInfoToList, 1.0, None),
}


@pytest.mark.parametrize("mode", MODES, ids=MODE_IDS)
@pytest.mark.parametrize("name", list(WRAPPERS))
def test_vector_wrapper_over_ours_equals_it_over_sync(name, mode):
    """Each Gymnasium vector wrapper over ours gives what it gives over SyncVectorEnv of the
    single envs, step for step (actions outside [-1, 1] for the action wrappers), and ends in
    the same state; RecordEpisodeStatistics' wall-clock ``t`` is left out. A wrapper that
    refuses an autoreset mode (NormalizeObservation takes NEXT_STEP only, the other
    observation wrappers refuse SAME_STEP) refuses both alike."""
    wrap, spread, state = WRAPPERS[name]
    try:
        b = wrap(make_sync(mode, cls=SyncKeepingOptions))
    except ValueError as e:  # a mode the wrapper refuses: then ours must be refused too
        with pytest.raises(ValueError, match="autoreset_mode"):
            wrap(make_ours(mode))
        assert "autoreset_mode" in str(e)
        return
    a = wrap(make_ours(mode))
    if name == "RescaleAction":
        assert a.action_space == b.action_space == batch_space(gym.spaces.Box(-2.0, 2.0, (4,), np.float32), N)
    ends = drive(
        a, b, steps=100, spread=spread, compare=lambda x, y, p: assert_same(without(x, "t"), without(y, "t"), p)
    )
    assert_varied_ends(ends, min_times=3)
    if state is not None:
        assert_same(state(a), state(b), f"{name} state")
    a.close()
    b.close()


def test_sync_vector_env_pops_reset_mask_from_the_callers_options():
    """Why the wrapper tests use SyncKeepingOptions: SyncVectorEnv mutates the options it is
    given (``reset_mask`` popped), ours does not."""
    ours_opts, sync_opts = {"reset_mask": np.ones(N, bool)}, {"reset_mask": np.ones(N, bool)}
    make_ours().reset(seed=0, options=ours_opts)
    make_sync().reset(seed=0, options=sync_opts)
    assert "reset_mask" in ours_opts and "reset_mask" not in sync_opts


# --- 1c. GallerySB3VecEnv against DummyVecEnv -----------------------------------------------


def make_sb3(n: int = N, **kw) -> vl_gym.sb3.GallerySB3VecEnv:
    return vl_gym.sb3.GallerySB3VecEnv(n, **{**ENV_KW, **kw})


def make_dummy(n: int = N, **kw):
    from stable_baselines3.common.vec_env import DummyVecEnv

    return DummyVecEnv([functools.partial(make_single, **kw) for _ in range(n)])


def assert_sb3_info_same(mine: dict, ref: dict, path: str) -> None:
    """Our per-step info holds a subset of DummyVecEnv's keys (plus ``is_success``, read from
    the final ``success``) with the same values; ``TimeLimit.truncated`` is in both, and
    ``terminal_observation`` in both or neither."""
    assert "TimeLimit.truncated" in mine and "TimeLimit.truncated" in ref, path
    assert ("terminal_observation" in mine) == ("terminal_observation" in ref), path
    for k, v in mine.items():
        want = bool(ref["success"]) if k == "is_success" else ref.get(k, KeyError(k))
        assert not isinstance(want, KeyError), f"{path}: {k!r} is not in DummyVecEnv's info"
        if isinstance(v, (np.ndarray, dict)):
            assert_same(v, want, f"{path}[{k!r}]")
        elif k in ("TimeLimit.truncated", "is_success"):
            assert type(v) is bool and v == want, f"{path}[{k!r}]: {v!r} != {want!r}"
        else:  # ours are floats, GalleryEnv's bool/int/float
            assert float(v) == float(want), f"{path}[{k!r}]: {v!r} != {want!r}"


def assert_sb3_same(mine, ref, path: str) -> None:
    if not isinstance(mine, tuple):  # a reset
        assert_same(mine, ref, path)
        return
    for j, what in enumerate(("obs", "rewards", "dones")):
        assert_same(mine[j], ref[j], f"{path} {what}")
    assert len(mine[3]) == len(ref[3])
    for i, (a, b) in enumerate(zip(mine[3], ref[3])):
        assert_sb3_info_same(without(a, "t"), without(b, "t"), f"{path} info[{i}]")


def drive_sb3(a, b, *, steps: int, seed=7, rng_seed: int = 0):
    """Seeds ``a`` and ``b`` through ``seed()``, resets and steps both with the same random
    actions, asserting equal outputs. Returns (step, row, "terminated" | "truncated") per end."""
    assert a.seed(seed) == b.seed(seed) == [seed + i for i in range(a.num_envs)]
    assert_sb3_same(a.reset(), b.reset(), "reset")
    rng = np.random.default_rng(rng_seed)
    ends = []
    for t in range(steps):
        act = random_actions(rng, a.num_envs)
        out = a.step(act)
        assert_sb3_same(out, b.step(act), f"step {t}")
        for i in np.flatnonzero(out[2]):
            ends.append((t, int(i), "truncated" if out[3][i]["TimeLimit.truncated"] else "terminated"))
    return ends


def test_sb3_equals_dummy_vec_env():
    """SB3 VecEnv equivalence: seeded through seed(), the same random actions give
    DummyVecEnv's obs, float32 rewards, dones and infos (terminal_observation,
    TimeLimit.truncated, the final episode entries) over episodes ending at different times;
    an unseeded reset afterwards draws the same next galleries in both."""
    ours, dummy = make_sb3(), make_dummy()
    ends = drive_sb3(ours, dummy, steps=150)
    assert_varied_ends(ends)
    assert_sb3_same(ours.reset(), dummy.reset(), "unseeded reset")
    rng = np.random.default_rng(1)
    for t in range(30):
        act = random_actions(rng)
        assert_sb3_same(ours.step(act), dummy.step(act), f"step {t} after the unseeded reset")


def test_sb3_reset_after_seed_reproduces_the_run():
    """``seed(s)`` then reset() reproduces the same episodes whatever ran before; seeds are
    used once (the next reset draws new galleries), as DummyVecEnv's."""

    def run(env, steps=45):
        rng = np.random.default_rng(8)
        out = [env.reset()]
        out += [env.step(random_actions(rng)) for _ in range(steps)]
        return out

    ours = make_sb3()
    ours.seed(123)
    first = run(ours)
    unseeded = ours.reset()
    assert not np.array_equal(unseeded, first[0])
    ours.seed(123)
    for t, (x, y) in enumerate(zip(run(ours), first)):
        assert_same(x, y, f"step {t - 1}")


def test_sb3_step_async_step_wait_and_close():
    """``step_async`` + ``step_wait`` is ``step``; step_wait without step_async is a clear
    error; close() twice is fine (as DummyVecEnv's)."""
    ours, dummy = make_sb3(), make_dummy()
    ours.seed(1)
    dummy.seed(1)
    ours.reset()
    dummy.reset()
    rng = np.random.default_rng(0)
    for t in range(10):
        act = random_actions(rng)
        ours.step_async(act)
        dummy.step_async(act)
        assert_sb3_same(ours.step_wait(), dummy.step_wait(), f"step {t}")
    with pytest.raises(RuntimeError, match="step_async"):
        ours.step_wait()
    for env in (ours, dummy):
        env.close()
        env.close()


def _sb3_wrappers():
    from stable_baselines3.common.vec_env import VecCheckNan, VecFrameStack, VecMonitor, VecNormalize

    return {
        "VecNormalize": (
            lambda e: VecNormalize(e, gamma=0.9),
            lambda w: (w.obs_rms.mean, w.obs_rms.var, w.ret_rms.mean, w.ret_rms.var, w.returns),
        ),
        "VecFrameStack": (lambda e: VecFrameStack(e, n_stack=3), lambda w: w.stacked_obs.stacked_obs),
        "VecMonitor": (VecMonitor, lambda w: (w.episode_returns, w.episode_lengths, w.episode_count)),
        "VecCheckNan": (lambda e: VecCheckNan(e, raise_exception=True), None),
        "VecNormalize(VecFrameStack(VecMonitor))": (
            lambda e: VecNormalize(VecFrameStack(VecMonitor(e), n_stack=2)),
            lambda w: (w.obs_rms.mean, w.ret_rms.var),
        ),
    }


@pytest.mark.parametrize(
    "name", ["VecNormalize", "VecFrameStack", "VecMonitor", "VecCheckNan", "VecNormalize(VecFrameStack(VecMonitor))"]
)
def test_sb3_wrapper_over_ours_equals_it_over_dummy(name):
    """Each SB3 VecEnv wrapper over ours gives what it gives over DummyVecEnv, step for step
    (terminal observations normalised/stacked, VecMonitor's episode entries without the
    wall-clock ``t``), and ends in the same state."""
    wrap, state = _sb3_wrappers()[name]
    a, b = wrap(make_sb3()), wrap(make_dummy())
    ends = drive_sb3(a, b, steps=100)
    assert_varied_ends(ends, min_times=3)
    if state is not None:
        assert_same(state(a), state(b), f"{name} state")


def test_sb3_vec_check_nan_refuses_nan_actions_as_over_dummy():
    """VecCheckNan raises the same error for a NaN action over both, before stepping."""
    from stable_baselines3.common.vec_env import VecCheckNan

    for venv in (make_sb3(), make_dummy()):
        env = VecCheckNan(venv, raise_exception=True)
        env.reset()
        with pytest.raises(ValueError, match="found nan in actions"):
            env.step(np.full((N, 4), np.nan, np.float32))


def test_sb3_vec_transpose_image_is_not_applicable():
    """VecTransposeImage applies to image observations only: it refuses ours as it refuses
    DummyVecEnv of the single envs (vector observations)."""
    from stable_baselines3.common.vec_env import VecTransposeImage

    for venv in (make_sb3(), make_dummy()):
        with pytest.raises(AssertionError):
            VecTransposeImage(venv)


def test_sb3_get_attr_set_attr_env_is_wrapped():
    """get_attr of the envs' shared attributes, set_attr for every env, env_is_wrapped and
    has_attr answer as DummyVecEnv's, one entry per index (None, an int, a list)."""
    from stable_baselines3.common.monitor import Monitor

    ours, dummy = make_sb3(), make_dummy()
    for indices in (None, 1, [0, 2], range(1, 3)):
        for attr in ("render_mode", "observation_space", "action_space", "config"):
            assert ours.get_attr(attr, indices) == dummy.get_attr(attr, indices), (attr, indices)
        assert ours.env_is_wrapped(Monitor, indices) == dummy.env_is_wrapped(Monitor, indices), indices
        assert ours.env_is_wrapped(gym.Wrapper, indices) == dummy.env_is_wrapped(gym.Wrapper, indices), indices
    for env in (ours, dummy):
        with pytest.raises(AttributeError):
            env.get_attr("no_such_attribute")
        assert not env.has_attr("no_such_attribute") and env.has_attr("render_mode")
        env.set_attr("tag", 42)
        assert env.get_attr("tag") == [42] * N and env.get_attr("tag", [3]) == [42]


def test_sb3_set_attr_honours_indices():
    """``set_attr(name, value, indices)`` changes only those envs (DummyVecEnv's semantics),
    or refuses a subset; it must not silently set every env."""
    ours, dummy = make_sb3(), make_dummy()
    for env in (ours, dummy):
        env.set_attr("tag", 0)
    dummy.set_attr("tag", 12, indices=[0, 1])
    assert dummy.get_attr("tag") == [12, 12, 0, 0]
    try:
        ours.set_attr("tag", 12, indices=[0, 1])
    except (ValueError, NotImplementedError, AttributeError):
        return  # refusing a subset is acceptable
    assert ours.get_attr("tag") == dummy.get_attr("tag")


def test_sb3_env_method_reaches_each_indexed_env():
    """``env_method("render", indices=[0, 2])`` returns envs 0 and 2's frames, as
    DummyVecEnv's (ours returns the adapter's tiled image of all envs, twice)."""
    ours, dummy = make_sb3(render_mode="rgb_array"), make_dummy(render_mode="rgb_array")
    drive_sb3(ours, dummy, steps=3)
    assert_same(ours.env_method("render", indices=[0, 2]), dummy.env_method("render", indices=[0, 2]))


def test_sb3_set_options():
    """``set_options``: a known option (gallery) applies to the next reset only, as
    DummyVecEnv's (autoresets and later resets use the config's galleries); per-env
    galleries are refused with a clear error."""
    ours, dummy = make_sb3(), make_dummy()
    paper = vl_gym.GalleryEnv(gallery="paper")
    paper.reset(seed=0)
    for env in (ours, dummy):
        env.set_options({"gallery": "paper"})
    ends = drive_sb3(ours, dummy, steps=60)
    assert ends, "an episode must end (and autoreset) within 60 steps"
    for env in (ours, dummy):
        env.set_options([{"gallery": "paper"}] * N)
    assert_sb3_same(ours.reset(), dummy.reset(), "reset with the paper gallery")
    assert all(ours.course(i)["walls"] == paper.course["walls"] for i in range(N))
    assert_sb3_same(ours.reset(), dummy.reset(), "the next reset, without options")
    assert all(ours.course(i)["walls"] != paper.course["walls"] for i in range(N))
    # Refused when given, naming the option, and nothing kept: the next reset has no options.
    with pytest.raises(vl_gym.ConfigError, match=r"options\[\"gallery\"\]: env 1's differs from env 0's") as e:
        ours.set_options([{"gallery": "paper"}] + [{}] * (N - 1))
    assert e.value.key == 'options["gallery"]'
    ours.reset()
    assert all(ours.course(i)["walls"] != paper.course["walls"] for i in range(N))


def test_sb3_unknown_option_treated_as_over_dummy():
    """An unknown ``set_options`` key is treated alike: ignored by both, or a ValueError
    naming it from ours (at set_options or reset) where GalleryEnv.reset refuses it too."""

    def outcome(env):
        try:
            env.set_options({"no_such_option": 1})
            env.seed(3)
            return env.reset()
        except ValueError as e:
            assert "no_such_option" in str(e)
            return "ValueError"

    ours, dummy = outcome(make_sb3()), outcome(make_dummy())
    assert isinstance(ours, str) == isinstance(dummy, str), (ours, dummy)
    if not isinstance(dummy, str):
        assert_same(ours, dummy)


def test_sb3_render_equals_dummy_vec_env():
    """``render_mode="rgb_array"``: render() and render("rgb_array") tile the same frames as
    DummyVecEnv's; get_images() gives its per-env frames."""
    ours, dummy = make_sb3(render_mode="rgb_array"), make_dummy(render_mode="rgb_array")
    drive_sb3(ours, dummy, steps=5)
    assert_same(list(ours.get_images()), list(dummy.get_images()), "get_images")
    assert_same(ours.render(), dummy.render(), "render()")
    assert_same(ours.render("rgb_array"), dummy.render("rgb_array"), "render('rgb_array')")


def test_sb3_render_human_does_not_recurse():
    """``render_mode="human"`` (GalleryEnv has it) is refused at construction with a ValueError
    naming it; and were it set, render() must not recurse: VecEnv.render then calls
    env_method("render"), which ours answers with each sub-env's frame instead of calling
    self.render() again."""
    with pytest.raises(ValueError, match="render_mode"):
        make_sb3(2, render_mode="human")
    env = make_sb3(2, render_mode="rgb_array")
    env.reset()
    env.render_mode = "human"  # past the constructor's check: VecEnv.render's "human" branch
    assert env.render() is None  # a RecursionError if env_method("render") came back here
    frames = env.env_method("render")
    assert len(frames) == 2 and all(f.shape == (288, 480, 3) and f.dtype == np.uint8 for f in frames)


def test_sb3_bad_render_mode_is_refused():
    """An unknown render_mode is a ValueError, as GalleryEnv's and GalleryVectorEnv's."""
    for make in (make_single, make_ours):
        with pytest.raises(ValueError, match="render_mode"):
            make(render_mode="bogus")
    with pytest.raises(ValueError, match="render_mode"):
        make_sb3(render_mode="bogus")


def test_sb3_video_recorder_frame_rate_as_dummy(tmp_path):
    """VecVideoRecorder reads the frame rate from the VecEnv's metadata: 10 fps (GalleryEnv's
    ``render_fps``) over DummyVecEnv, so over ours too."""
    from stable_baselines3.common.vec_env import VecVideoRecorder

    fps = [
        VecVideoRecorder(venv, str(tmp_path / name), lambda step: False).frames_per_sec
        for name, venv in (("ours", make_sb3(render_mode="rgb_array")), ("dummy", make_dummy(render_mode="rgb_array")))
    ]
    assert fps[0] == fps[1] == 10
