"""`vl-gym bench`: each row is a real env of the size it names, stepped for the time it was given."""

import json
import time

import gymnasium as gym
import numpy as np

from vl_gym import cli
from vl_gym.lab import bench


def _counting_rate(calls):
    """``bench.rate`` that also records the env stepped, the env steps it took while timed, and its wall time."""
    real_rate = bench.rate

    def rate(env, seconds, seed=0):
        counted = [0]
        step = env.step

        def counting_step(action):
            counted[0] += env.num_envs
            return step(action)

        env.step = counting_step
        start = time.perf_counter()
        value = real_rate(env, seconds, seed)
        calls.append(
            {
                "num_envs": env.num_envs,
                "threads": getattr(env, "num_threads", None),
                "gallery": getattr(env, "config", {}).get("gallery", {}).get("kind"),
                "rate": value,
                "timed_steps": counted[0] - env.num_envs,
                "wall_s": time.perf_counter() - start,
            }
        )
        return value

    return rate


def test_rate_is_env_steps_over_the_time_they_took():
    calls = []
    env = gym.make_vec("vl_gym/Gallery-v0", num_envs=8, vectorization_mode="vector_entry_point")
    value = _counting_rate(calls)(env, 0.2)
    (c,) = calls
    assert c["timed_steps"] > 0 and c["timed_steps"] % 8 == 0
    # steps / rate is the timed span: at least the time asked for, at most the whole call (with reset and warm-up).
    assert 0.2 <= c["timed_steps"] / value <= c["wall_s"]


def test_bench_rows(tmp_path, monkeypatch):
    calls = []
    monkeypatch.setattr(bench, "rate", _counting_rate(calls))
    # No subprocesses in tests: SyncVectorEnv stands in for AsyncVectorEnv.
    real = bench.python_vectorised
    monkeypatch.setattr(bench, "python_vectorised", lambda mode, b, s: real("sync", b, s))
    out, png = tmp_path / "bench.json", tmp_path / "bench.png"
    seconds = 0.1
    assert (
        cli.main(["bench", "--quick", "--seconds", str(seconds), "--no-sb3", "--json", str(out), "--plot", str(png)])
        == 0
    )
    res = json.loads(out.read_text())
    rows, by_rate = res["env_steps_per_s"], {c["rate"]: c for c in calls}
    native = {(b, t): rows.pop(f"native B={b} threads={t}") for b in (1, 64, 1024) for t in (1, 2)}
    for (b, t), value in native.items():  # each from an env of that size and thread count, really stepped
        c = by_rate[value]
        assert (c["num_envs"], c["threads"]) == (b, t)
        assert seconds <= c["timed_steps"] / value <= c["wall_s"]
    never_end = rows.pop("native B=1024 threads=2, episodes never end")
    assert (by_rate[never_end]["num_envs"], by_rate[never_end]["threads"]) == (1024, 2)
    pooled = rows.pop("native B=1024 threads=2, a pool of 1024 galleries")
    assert (by_rate[pooled]["num_envs"], by_rate[pooled]["gallery"]) == (1024, "pool")
    assert by_rate[native[1024, 2]]["gallery"] == "random"
    sync = rows.pop("gymnasium SyncVectorEnv B=64")
    async_ = rows.pop("gymnasium AsyncVectorEnv B=64")
    assert by_rate[sync]["num_envs"] == by_rate[async_]["num_envs"] == 64
    core, numpy_ref = rows.pop("core, paper gallery, no resets, B=1024"), rows.pop("NumPy reference, same task, B=1024")
    assert by_rate[core]["num_envs"] == 1024 and numpy_ref > 0  # the reference times itself
    assert rows == {}  # no other rows
    best64 = max(native[64, 1], native[64, 2])
    assert res["ratios"] == {
        "native B=1024 threads=2: autoreset / episodes never end": native[1024, 2] / never_end,
        "native B=1024 threads=2: galleries built at reset / from a pool": native[1024, 2] / pooled,
        "native B=64 / SyncVectorEnv B=64": best64 / sync,
        "native B=64 / AsyncVectorEnv B=64": best64 / async_,
        "core / NumPy reference, B=1024": core / numpy_ref,
    }
    # What the bench exists to show (each by a factor of 4 or more on a 2-core machine): one native
    # batch step of 64 envs beats 64 Python envs stepped in turn, and a batch beats one env a call.
    assert native[64, 1] > sync and native[64, 1] > native[1, 1]
    assert res["seconds_per_row"] == seconds and np.isfinite(list(res["ratios"].values())).all()
    assert png.stat().st_size > 10_000


def test_bench_refuses_a_non_positive_time(capsys):
    assert cli.main(["bench", "--seconds", "0"]) == 2
    assert "vl-gym bench: error: --seconds: must be > 0" in capsys.readouterr().err
