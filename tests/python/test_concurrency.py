"""Thread safety of the facades.

- Envs of their own, stepped from two Python threads at once (the vector cores release the
  GIL), give exactly the results of stepping them one after the other.
- One env stepped from two threads at once either works or raises a clear Python exception,
  and is never crashed, hung or left corrupt: after the contention it continues exactly as an
  env that made the same number of steps, and a seeded reset reproduces a fresh env. These
  runs are in a subprocess (a crash or a hang then fails the test, not the test run) with a
  tiny GIL switch interval so the threads interleave as much as they can.
- Where results under contention are not consistent, a forced interleaving (one thread
  pausing just after the native step, as a GIL switch there would) shows it deterministically.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading
from collections import Counter
from typing import Any

import numpy as np
import pytest
from gymnasium.utils.env_checker import data_equivalence
from gymnasium.vector import AutoresetMode

import vl_gym

N = 8
COURSE = {"kind": "random", "length_m": [2.0, 2.5], "difficulty": 1.0}
ENV_KW: dict[str, Any] = {"gallery": COURSE, "max_episode_steps": 40}
# A long straight course walked slowly, collisions not ending it: one episode for thousands of steps.
CALM_KW: dict[str, Any] = {
    "gallery": {"kind": "random", "difficulty": 0.0, "length_m": [15.0, 15.0]},
    "terminate_on_collision": False,
    "max_episode_steps": 100_000,
}
JOIN_TIMEOUT_S = 60.0


def run_in_threads(*fns, timeout: float = JOIN_TIMEOUT_S) -> list[Any]:
    """Runs each function in its own thread, all released at once by a barrier; their
    results in order. A thread still running after ``timeout`` fails the test (a hang); an
    exception in a thread is re-raised here."""
    barrier = threading.Barrier(len(fns))
    results: list[Any] = [None] * len(fns)
    errors: list[BaseException | None] = [None] * len(fns)

    def body(k: int) -> None:
        try:
            barrier.wait(timeout)
            results[k] = fns[k]()
        except BaseException as e:  # noqa: BLE001 - reported in the calling thread
            errors[k] = e

    threads = [threading.Thread(target=body, args=(k,), daemon=True) for k in range(len(fns))]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout)
    assert not any(t.is_alive() for t in threads), f"a thread was still running after {timeout} s (hang)"
    for e in errors:
        if e is not None:
            raise e
    return results


def actions(rng: np.random.Generator, shape: tuple[int, ...]) -> np.ndarray:
    a = rng.uniform(-1, 1, shape)
    a[..., 0] = rng.uniform(0, 1, shape[:-1])  # forward: episodes end
    return a.astype(np.float32)


# --- rollouts, each returning everything the env gave back -----------------------------------


def vector_rollout(seed: int, mode=AutoresetMode.NEXT_STEP, steps: int = 300) -> list:
    env = vl_gym.GalleryVectorEnv(N, autoreset_mode=mode, num_threads=2, **ENV_KW)
    rng = np.random.default_rng(seed)
    out = [env.reset(seed=seed)]
    for _ in range(steps):
        step = env.step(actions(rng, (N, 4)))
        out.append(step)
        done = step[2] | step[3]
        if mode == AutoresetMode.DISABLED and done.any():
            out.append(env.reset(seed=[int(s) for s in rng.integers(1000, size=N)], options={"reset_mask": done}))
    return out


def sb3_rollout(seed: int, steps: int = 300) -> list:
    from vl_gym.sb3 import GallerySB3VecEnv

    env = GallerySB3VecEnv(N, num_threads=2, **ENV_KW)
    env.seed(seed)
    rng = np.random.default_rng(seed)
    return [env.reset()] + [env.step(actions(rng, (N, 4))) for _ in range(steps)]


def single_rollout(seed: int, steps: int = 300) -> list:
    env = vl_gym.GalleryEnv(**ENV_KW)
    rng = np.random.default_rng(seed)
    out = [env.reset(seed=seed)]
    for _ in range(steps):
        step = env.step(actions(rng, (4,)))
        out.append(step)
        if step[2] or step[3]:
            out.append(env.reset())
    return out


ROLLOUTS = {
    "vector NEXT_STEP": lambda s: vector_rollout(s, AutoresetMode.NEXT_STEP),
    "vector SAME_STEP": lambda s: vector_rollout(s, AutoresetMode.SAME_STEP),
    "vector DISABLED": lambda s: vector_rollout(s, AutoresetMode.DISABLED),
    "sb3": sb3_rollout,
    "single": single_rollout,
}


@pytest.mark.parametrize(
    "kinds",
    [
        ("vector NEXT_STEP", "vector NEXT_STEP"),
        ("vector SAME_STEP", "vector SAME_STEP"),
        ("vector DISABLED", "vector DISABLED"),
        ("sb3", "sb3"),
        ("single", "single"),
        ("vector NEXT_STEP", "sb3"),
    ],
    ids=lambda k: "+".join(k),
)
def test_own_envs_in_two_threads_equal_one_after_the_other(kinds):
    """Two threads each stepping an env of their own (300 steps, episodes ending all along)
    get exactly the results of the same two runs made one after the other."""
    seeds = (1, 2)
    alone = [ROLLOUTS[kind](seed) for kind, seed in zip(kinds, seeds)]
    together = run_in_threads(*(lambda kind=kind, seed=seed: ROLLOUTS[kind](seed) for kind, seed in zip(kinds, seeds)))
    for kind, a, b in zip(kinds, alone, together):
        assert len(a) == len(b)
        for t, (x, y) in enumerate(zip(a, b)):
            assert data_equivalence(x, y, exact=True), f"{kind}: entry {t} differs when run in a thread"


# --- one env, two threads --------------------------------------------------------------------


def _make_shared(kind: str):
    """An env on the calm course and an action that keeps it in one episode."""
    if kind == "vector":
        return vl_gym.GalleryVectorEnv(N, num_threads=2, **CALM_KW), np.full((N, 4), -0.8, np.float32)
    if kind == "sb3":
        from vl_gym.sb3 import GallerySB3VecEnv

        return GallerySB3VecEnv(N, num_threads=2, **CALM_KW), np.full((N, 4), -0.8, np.float32)
    return vl_gym.GalleryEnv(**CALM_KW), np.array([-0.8, 0.0, 0.1, -0.1], np.float32)


def _reset(kind: str, env, seed: int):
    if kind == "sb3":
        env.seed(seed)
        return env.reset()
    return env.reset(seed=seed)


def contend(kind: str, calls: int = 1500) -> dict[str, Any]:
    """Two threads step one shared env with the same action ``calls`` times each (run in a
    subprocess by the test). Returns what happened: the steps made, the exceptions raised
    (and whether each was a plain ``Exception``), whether the env then continues exactly as a
    lone env that made as many steps, whether a seeded reset reproduces a fresh env, and how
    many returned observations were none of the lone env's (not asserted: see the forced
    interleaving test)."""
    sys.setswitchinterval(1e-6)  # switch threads as often as possible
    env, act = _make_shared(kind)
    _reset(kind, env, 5)
    got: list[list[np.ndarray]] = [[], []]
    errors: Counter = Counter()
    unclear: Counter = Counter()

    def worker(k: int):
        def run():
            for _ in range(calls):
                try:
                    got[k].append(env.step(act)[0].copy())
                except BaseException as e:  # noqa: BLE001 - recorded: the test checks them
                    errors[f"{type(e).__name__}: {e}"] += 1
                    if not isinstance(e, Exception) or isinstance(e, SystemError) or not str(e):
                        unclear[f"{type(e).__module__}.{type(e).__name__}: {e}"] += 1

        return run

    run_in_threads(worker(0), worker(1))
    steps = len(got[0]) + len(got[1])
    ref, _ = _make_shared(kind)
    _reset(kind, ref, 5)
    trajectory = {ref.step(act)[0].tobytes() for _ in range(steps)}
    state_intact = all(data_equivalence(env.step(act), ref.step(act), exact=True) for _ in range(3))
    fresh, _ = _make_shared(kind)
    same = [data_equivalence(_reset(kind, env, 77), _reset(kind, fresh, 77), exact=True)]
    rng = np.random.default_rng(0)
    for _ in range(60):
        a = actions(rng, act.shape)
        same.append(data_equivalence(env.step(a), fresh.step(a), exact=True))
    return {
        "steps": steps,
        "errors": dict(errors),
        "unclear_errors": dict(unclear),
        "state_intact": bool(state_intact),
        "reset_reproduces": all(same),
        "returned_not_in_trajectory": sum(o.tobytes() not in trajectory for g in got for o in g),
    }


def run_contention(kind: str) -> dict[str, Any]:
    """``contend(kind)`` in a fresh interpreter importing the same vl_gym as this one; a crash
    or a hang fails here with the child's output."""
    here = os.path.dirname(os.path.abspath(__file__))
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(p for p in sys.path if p)}
    code = f"import json, test_concurrency as t; print(json.dumps(t.contend({kind!r})))"
    try:
        proc = subprocess.run(
            [sys.executable, "-c", code], cwd=here, env=env, capture_output=True, text=True, timeout=120
        )
    except subprocess.TimeoutExpired as e:
        pytest.fail(f"{kind}: contention hung (no answer in {e.timeout} s)")
    assert proc.returncode == 0, f"{kind}: the child died (exit {proc.returncode}):\n{proc.stderr[-3000:]}"
    return json.loads(proc.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize("kind", ["vector", "sb3", "single"])
def test_one_env_stepped_from_two_threads_fails_cleanly_or_works(kind):
    """One env stepped from two threads at once (1500 calls each): every call returns or
    raises a plain Python exception with a message (no crash, hang or panic); afterwards the
    env continues exactly as one that made as many steps (no step half made), and a seeded
    reset reproduces a fresh env."""
    summary = run_contention(kind)
    assert summary["steps"] > 0, summary
    assert summary["unclear_errors"] == {}, summary
    assert summary["state_intact"], summary
    assert summary["reset_reproduces"], summary


class PauseAfterNativeStep:
    """Stands in for an env's native core: the first thread whose native step returns then
    waits until released, as a GIL switch at that point would make it (the native step has
    returned, its outputs are not yet read)."""

    def __init__(self, core):
        self._core = core
        self._first: int | None = None
        self.paused = threading.Event()
        self.release = threading.Event()

    def step(self, *args):
        result = self._core.step(*args)
        if self._first is None:
            self._first = threading.get_ident()
            self.paused.set()
            self.release.wait(JOIN_TIMEOUT_S)
        return result

    def __getattr__(self, name):
        return getattr(self._core, name)


def _install(kind: str, env) -> PauseAfterNativeStep:
    """Puts a PauseAfterNativeStep in front of ``env``'s native core: the vector envs' batch
    steps ``env.batch.core``; the single env steps the core ``env.core`` returns, which no public
    name replaces, so the test sets the attribute behind it by name."""
    if kind == "single":
        hook = PauseAfterNativeStep(env.core)
        vars(env)["_core"] = hook
    else:
        hook = PauseAfterNativeStep(env.batch.core)
        env.batch.core = hook
    return hook


@pytest.mark.parametrize("kind", ["vector", "sb3", "single"])
def test_interleaved_steps_each_return_their_own_results(kind):
    """Thread 1's step pauses just after its native step; thread 2 steps meanwhile. Each call
    must then return its own step's results (or thread 2's call raise, or wait for thread 1):
    never thread 1 returning thread 2's step."""
    env, act = _make_shared(kind)
    ref, _ = _make_shared(kind)
    _reset(kind, env, 5)
    _reset(kind, ref, 5)
    want = [ref.step(act), ref.step(act)]
    hook = _install(kind, env)
    got: dict[str, Any] = {}

    def first():
        got["first"] = env.step(act)

    def second():
        hook.paused.wait(JOIN_TIMEOUT_S)
        inner = threading.Thread(target=lambda: got.__setitem__("second", _call(env.step, act)), daemon=True)
        inner.start()
        inner.join(0.5)  # a step that waits for thread 1 would wait forever: release it anyway
        hook.release.set()
        inner.join(JOIN_TIMEOUT_S)

    run_in_threads(first, second)
    assert_own_results(got["first"], want[0], "thread 1")
    if not isinstance(got["second"], Exception):
        assert_own_results(got["second"], want[1], "thread 2")


def assert_own_results(got: tuple, want: tuple, who: str) -> None:
    differ = [i for i, (x, y) in enumerate(zip(got, want)) if not data_equivalence(x, y, exact=True)]
    assert not differ, f"{who} got another step's results: entries {differ} of its step's tuple differ"


def _call(fn, *args):
    try:
        return fn(*args)
    except Exception as e:  # noqa: BLE001 - a clear refusal is an acceptable answer
        return e
