"""``python -m vl_gym.cli``: the same as ``vl-gym``."""

from . import main

raise SystemExit(main())
