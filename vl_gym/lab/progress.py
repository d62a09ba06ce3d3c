"""Progress bars of the long jobs (training, evaluation, robustness, sweeps), drawn by tqdm on
stderr so that what a job prints on stdout is unchanged.

``progress`` is ``True`` (draw one), ``False`` (never: ``--no-progress``) or ``None`` (the
default: only when stderr is a terminal, so logs and pipes get none). A bar only counts: it
never changes what a job computes.
"""

from __future__ import annotations

import sys


def enabled(progress: bool | None) -> bool:
    """Whether a bar is drawn for ``progress`` (``None``: when stderr is a terminal)."""
    if progress is None:
        return bool(getattr(sys.stderr, "isatty", lambda: False)())
    if not isinstance(progress, bool):
        raise TypeError(f"progress must be True, False or None, got {progress!r}")
    return progress


def bar(total: int | None, desc: str, progress: bool | None = None, unit: str = "it"):
    """A tqdm bar of ``total`` steps named ``desc`` on stderr (a disabled one if not
    :func:`enabled`); use it as a context manager and call ``update(n)``."""
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, unit=unit, file=sys.stderr, disable=not enabled(progress), dynamic_ncols=True)
