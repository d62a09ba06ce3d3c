"""Per-env seeds of independent random streams, one set per run seed and purpose.

``stream_seeds(seed, n, purpose)[i]`` seeds env i. It is drawn from
``numpy.random.SeedSequence(seed, spawn_key=(p,)).spawn(n)[i]``, where ``p`` is the purpose's
index in ``PURPOSES`` ("train" 0, "eval" 1, "adversarial" 2, "imitation" 3): distinct run seeds and purposes
give statistically independent streams (with ``seed + i``, runs seeded 0 and 1 would share all
but one of their envs' streams).

Each seed is 63 bits: bit 62 set, bits 60-61 the purpose's index, bits 0-59 from the
SeedSequence. Hence, for any run seeds:

- it is at least 2**62, so it never equals a seed below that, e.g. a gallery of
  ``vl-gym evaluate`` (2,000,000 up) or any hand-picked seed;
- the purposes never share a seed (their bits 60-61 differ);
- within one purpose, two streams share a seed only if 60 hashed bits agree: for N streams in
  all, with probability below N**2 / 2**61 (under 2e-14 for three runs of 64 envs).

An env is seeded once and draws its later episodes from that seed's generator, so these seeds
name the streams: distinct seeds, distinct generators.
"""

from __future__ import annotations

import numpy as np

from ..config import config_error

PURPOSES = ("train", "eval", "adversarial", "imitation")  # at most four: two bits tag them
STREAM_BASE = 2**62  # every stream seed is at least this; seeds below it are free for fixed galleries
_RANDOM_BITS = 60


def _index(purpose: str) -> int:
    if purpose not in PURPOSES:
        raise config_error("purpose", f"must be one of {PURPOSES}, got {purpose!r}")
    return PURPOSES.index(purpose)


def stream_seeds(seed: int, n: int, purpose: str = "train") -> list[int]:
    """The seeds of envs 0..n-1 for run seed ``seed`` (a non-negative integer) and ``purpose``
    (one of ``PURPOSES``); see the module docstring. A bad argument is a ``ConfigError`` naming it."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise config_error("seed", f"must be a non-negative integer, got {seed!r}")
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise config_error("n", f"must be a positive integer, got {n!r}")
    p = _index(purpose)
    tag = STREAM_BASE | (p << _RANDOM_BITS)
    children = np.random.SeedSequence(int(seed), spawn_key=(p,)).spawn(int(n))
    return [tag | (int(c.generate_state(1, np.uint64)[0]) & (2**_RANDOM_BITS - 1)) for c in children]


def describe(seed: int | str, n: int | str, purpose: str = "train") -> str:
    """How ``stream_seeds(seed, n, purpose)`` is derived, for a report; ``seed`` and ``n`` may be
    names: e.g. "SeedSequence(seed, spawn_key=(0,)).spawn(num_envs), 63-bit seeds >= 2^62 tagged 'train'"."""
    return f"SeedSequence({seed}, spawn_key=({_index(purpose)},)).spawn({n}), 63-bit seeds >= 2^62 tagged {purpose!r}"
