"""DAgger's checkpoint: everything an interrupted imitation needs to go on exactly as if it had
not stopped, written after every iteration into the run folder (``imitation_checkpoint.pt``).

It holds the iteration to run next, the records so far, the aggregated dataset (raw
observations and labels), the student's parameters and its optimiser's state, the
``VecNormalize`` statistics, every random generator's state (the loop's own, the mutants' and
the hard levels', numpy's, Python's and torch's global ones), the hard levels held and the
mutants' failures to replay, and the settings it was made with.

The native env's state is not saved: :func:`~vl_gym.lab.imitation.imitate` resets every env at
the start of each iteration from seeds of (run seed, iteration) (:func:`iteration_seeds`), in a
run that was never interrupted as in a resumed one, so that an iteration's rollouts depend only
on what the checkpoint holds.

The file is written whole to a temporary file beside it and then renamed over the old one
(``os.replace``), so a run stopped at any moment (Ctrl-C included) leaves either the previous
checkpoint or the new one, never part of one.
"""

from __future__ import annotations

import os
import pickle
import random
from pathlib import Path
from typing import Any

import numpy as np

from ..config import config_error
from .seeds import STREAM_BASE, stream_seeds

FILE = "imitation_checkpoint.pt"
_RANDOM_BITS = 60


def iteration_seeds(seed: int, iteration: int, n: int) -> list[int]:
    """The seeds the ``n`` training envs are reset with at the start of DAgger iteration
    ``iteration``: at 0, the envs' own ``"train"`` streams (``stream_seeds(seed, n, "train")``);
    later, ``SeedSequence(seed, spawn_key=(0, iteration)).spawn(n)``, tagged as ``"train"``
    streams (63 bits, at least 2**62), distinct from the first with overwhelming probability."""
    if iteration == 0:
        return stream_seeds(seed, n, "train")
    children = np.random.SeedSequence(int(seed), spawn_key=(0, int(iteration))).spawn(int(n))
    return [STREAM_BASE | (int(c.generate_state(1, np.uint64)[0]) & (2**_RANDOM_BITS - 1)) for c in children]


def global_rng_states() -> dict[str, Any]:
    """The global generators' states: numpy's legacy one, Python's and torch's."""
    import torch as th

    return {"numpy": np.random.get_state(), "python": random.getstate(), "torch": th.get_rng_state()}


def set_global_rng_states(states: dict[str, Any]) -> None:
    """Restores what :func:`global_rng_states` returned."""
    import torch as th

    np.random.set_state(states["numpy"])
    random.setstate(states["python"])
    th.set_rng_state(states["torch"])


def save_state(path: str | os.PathLike, state: dict[str, Any]) -> None:
    """Writes ``state`` to ``path`` atomically: to ``<path>.tmp`` first, then renamed over ``path``."""
    import torch as th

    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "wb") as f:
        th.save(state, f)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def load_state(path: str | os.PathLike, settings: dict[str, Any]) -> dict[str, Any]:
    """The checkpoint at ``path``; a ``ConfigError`` naming ``--resume`` if it cannot be read or
    was made with other ``settings`` (the imitation config, the run seed and the env count)."""
    import torch as th

    try:
        with open(path, "rb") as f:
            state = th.load(f, weights_only=False)  # the run's own file: numpy arrays and states
    except (OSError, EOFError, RuntimeError, ValueError, pickle.UnpicklingError) as e:
        raise config_error("--resume", f"cannot read the DAgger checkpoint {str(path)!r}: {e}") from None
    if state.get("settings") != settings:
        changed = sorted(k for k in settings if state.get("settings", {}).get(k) != settings[k])
        raise config_error(
            "--resume", f"the DAgger checkpoint {str(path)!r} was made with other settings: {', '.join(changed)}"
        )
    return state
