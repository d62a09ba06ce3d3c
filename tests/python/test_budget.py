"""The memory budget: sizes past it are refused before anything is allocated, naming the key and
the estimate; the estimate bounds what a batch really takes; a batch just inside it runs."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

import vl_gym

CAP = 4 * 2**30  # address space of each child process

CHILD = r"""
import json, resource, sys
resource.setrlimit(resource.RLIMIT_AS, ({cap}, {cap}))
import vl_gym
kwargs, num_envs = json.loads(sys.stdin.read()), int(sys.argv[1])
try:
    v = vl_gym.GalleryVectorEnv(num_envs, **kwargs)
    v.reset(seed=0)
    v.step(v.action_space.sample())
    # VmHWM, not ru_maxrss: the latter keeps the forking parent's peak across exec.
    hwm = next(l for l in open("/proc/self/status") if l.startswith("VmHWM:"))
    print(json.dumps({{"peak": int(hwm.split()[1]) * 1024}}))
except vl_gym.ConfigError as e:
    print(json.dumps({{"key": e.key, "reason": str(e)}}))
"""


def child(kwargs: dict, num_envs: int) -> dict:
    out = subprocess.run(
        [sys.executable, "-c", CHILD.format(cap=CAP), str(num_envs)],
        input=json.dumps(kwargs),
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == 0, out.stderr[-2000:]
    return json.loads(out.stdout)


def two_links(n: int) -> dict:
    half = n // 2
    links = [{"agents": list(range(half + 1)), "spacing_m": 0.07}, {"agents": list(range(half, n)), "spacing_m": 0.07}]
    return {"n_agents": n, "links": links}


@pytest.mark.parametrize(
    ("kwargs", "num_envs", "key"),
    [
        ({}, 10**7, "num_envs"),
        ({}, 2**62, "num_envs"),
        ({"dt": 1e-9, "disturbances": {"broadcast_delay_s": 10.0}}, 1, "disturbances.broadcast_delay_s"),
        ({"gallery": {"kind": "pool", "size": 65536, "random": {"length_m": [1000.0, 1000.0]}}}, 1, "gallery.size"),
        ({"gallery": {"kind": "random", "length_m": [4.0, 1000.0]}}, 10**5, "num_envs"),
        ({"linkage": two_links(2 * 10**5), "memory_budget_mb": 10.0}, 1, "linkage"),
    ],
)
def test_sizes_past_the_budget_are_refused_before_allocating(kwargs, num_envs, key):
    out = child(kwargs, num_envs)
    assert out.get("key") == key, out
    assert "past the memory budget" in out["reason"] and "would allocate about" in out["reason"]


@pytest.mark.parametrize(
    "kwargs",
    [
        {},
        {"disturbances": {"broadcast_delay_s": 2.0}, "dt": 0.001},
        {"linkage": two_links(401)},
        {"gallery": {"kind": "random", "length_m": [40.0, 40.0]}},
    ],
    ids=["default", "delay", "agents", "long courses"],
)
def test_the_estimate_bounds_a_batch_and_a_batch_near_the_budget_runs(kwargs):
    cfg = vl_gym.build_env_config(**kwargs)
    num_envs = max(2, int(200e6 / vl_gym.memory_estimate(cfg, 1)))  # about 200 MB of envs
    # What num_envs envs take over one env's process, against the estimate of the difference.
    taken = child(kwargs, num_envs)["peak"] - child(kwargs, 1)["peak"]
    estimate = vl_gym.memory_estimate(cfg, num_envs)
    assert taken <= estimate - vl_gym.memory_estimate(cfg, 1) <= 5 * taken, (taken, estimate)
    # Just inside the budget the batch runs; just past it, it is refused naming num_envs.
    budget_mb = estimate / 1e6
    assert "peak" in child({**kwargs, "memory_budget_mb": budget_mb * 1.01}, num_envs)
    refused = child({**kwargs, "memory_budget_mb": budget_mb * 1.01}, int(num_envs * 1.05) + 1)
    assert refused.get("key") == "num_envs", refused
