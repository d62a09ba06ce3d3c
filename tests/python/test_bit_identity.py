"""Recorded behaviour through the Python facades: hashes of the exact bytes of observations,
rewards, flags and infos over seeded episodes of the single env, the native vector env, the
SB3 VecEnv and the analytic planners, checked against ``tests/fixtures/facades.json``
(recorded before the re-layout by layer). ``VL_GYM_RECORD=1 pytest
tests/python/test_bit_identity.py`` rewrites the file (only for an intended change)."""

import hashlib
import json
import os
from pathlib import Path

import numpy as np
from gymnasium.vector import AutoresetMode

from vl_gym import GalleryEnv, GalleryVectorEnv
from vl_gym.baselines import GeometricPlanner, PaperSchedule
from vl_gym.sb3 import GallerySB3VecEnv

FIXTURE = Path(__file__).resolve().parents[1] / "fixtures" / "facades.json"
ALIASES = {"is_success": "success", "_is_success": "_success"}
"""Info keys of the Gymnasium facades that repeat another under the name SB3 reads, added after
the recording (the SB3 VecEnv's ended episodes had ``is_success`` already, and hash it)."""


class _Hash:
    def __init__(self, aliases: dict[str, str] | None = None):
        self.h = hashlib.sha256()
        self.aliases = aliases or {}

    def add(self, x):
        if isinstance(x, dict):
            for k in sorted(x):
                if k in self.aliases:  # a copy of another key, hashed under that one
                    np.testing.assert_array_equal(x[k], x[self.aliases[k]])
                    continue
                self.h.update(k.encode())
                self.add(x[k])
        elif isinstance(x, np.ndarray) and x.dtype == object:
            for v in x:
                self.add(v)
        elif isinstance(x, (list, tuple)):
            for v in x:
                self.add(v)
        elif x is None:
            self.h.update(b"none")
        else:
            a = np.asarray(x)
            self.h.update(a.dtype.str.encode() + a.tobytes())

    def hex(self):
        return self.h.hexdigest()[:16]


def _single(policy=None, **kw):
    env = GalleryEnv(**kw)
    rng = np.random.default_rng(1)
    h = _Hash(ALIASES)
    pol = policy(env) if policy else None
    for seed in range(4):
        obs, info = env.reset(seed=seed)
        h.add([obs, info])
        for _ in range(300):
            a = pol.predict(obs)[0] if pol else rng.uniform(-1, 1, env.action_space.shape).astype(np.float32)
            h.add(a)
            obs, r, te, tr, info = env.step(a)
            h.add([obs, r, te, tr, info])
            if te or tr:
                break
    return h.hex()


def _vector(mode):
    env = GalleryVectorEnv(7, autoreset_mode=mode)
    rng = np.random.default_rng(2)
    h = _Hash(ALIASES)
    h.add(list(env.reset(seed=10)))
    for _ in range(80):
        out = env.step(rng.uniform(-1, 1, env.action_space.shape).astype(np.float32))
        h.add(list(out))
        if mode == AutoresetMode.DISABLED and (out[2] | out[3]).any():
            h.add(list(env.reset(options={"reset_mask": out[2] | out[3]})))
    return h.hex()


def _sb3():
    env = GallerySB3VecEnv(5, difficulty=0.8)
    env.seed(3)
    rng = np.random.default_rng(3)
    h = _Hash()
    h.add(env.reset())
    for _ in range(80):
        obs, r, d, infos = env.step(rng.uniform(-1, 1, (5, 4)).astype(np.float32))
        h.add([obs, r, d, infos])
    return h.hex()


def _record():
    out = {
        "single_random": _single(),
        "single_paper": _single(gallery="paper"),
        "geometric_d1": _single(GeometricPlanner, difficulty=1.0),
        "geometric_3link": _single(GeometricPlanner, linkage="3link"),
        "paper_schedule_paper": _single(PaperSchedule, gallery="paper"),
        "sb3": _sb3(),
    }
    for mode in AutoresetMode:
        out[f"vector_{mode.value}"] = _vector(mode)
    return out


def test_facades_are_bit_identical_to_the_recording():
    now = _record()
    if os.environ.get("VL_GYM_RECORD"):
        FIXTURE.write_text(json.dumps(now, indent=2, sort_keys=True) + "\n")
        return
    want = json.loads(FIXTURE.read_text())
    assert sorted(want) == sorted(now)
    assert {k for k in want if want[k] != now[k]} == set()
