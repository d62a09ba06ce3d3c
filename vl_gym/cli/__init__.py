"""The ``vl-gym`` command: one module of this package per sub-command, each ``register``ing its parser.

- ``vl-gym reproduce [--out DIR]``: the paper's five simulations, PNG figures and ``summary.md``.
- ``vl-gym simulate CONFIG [--plot FILE]``: one scenario's metrics as JSON.
- ``vl-gym check GALLERY``: whether a gallery can be flown, its margin and its bottleneck
  (see ``vl_gym.certificate``).
- ``vl-gym train``, ``evaluate``, ``export``, ``robustness``, ``sweep`` and ``bench``: see
  ``vl_gym.lab.train``, ``vl_gym.lab.evaluate``, ``vl_gym.lab.export``, ``vl_gym.lab.robustness``,
  ``vl_gym.lab.sweep`` and ``vl_gym.lab.bench``
  (``vl-gym train --help``).

The sub-commands import torch, stable-baselines3 and Ray only when they run. They check their
arguments before any work: a bad one is a one-line error naming it (exit code 2), and the
missing folders of output paths (``--out``, ``--json``, ``--plot``, the runs directory) are
created first (see ``paths``).
"""

from __future__ import annotations

import argparse
import sys

from . import bench, check, evaluate, export, reproduce, robustness, simulate, sweep, train

DESCRIPTION = "Virtual-linkage formation control: the paper's simulations, and policies for the gallery envs."
COMMANDS = (reproduce, simulate, check, train, evaluate, export, robustness, sweep, bench)


def main(argv: list[str] | None = None) -> int:
    """Run ``vl-gym`` with ``argv`` (default ``sys.argv[1:]``); a ``ValueError`` is exit code 2."""
    parser = argparse.ArgumentParser(prog="vl-gym", description=DESCRIPTION)
    subparsers = parser.add_subparsers(dest="command", required=True)
    for command in COMMANDS:
        command.register(subparsers)
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except ValueError as e:
        print(f"vl-gym {args.command}: error: {e}", file=sys.stderr)
        return 2
