"""Type stubs for the Rust extension module ``vl_gym._core``."""

from typing import Any

import numpy as np

__version__: str

def load_scenario(text: str, format: str) -> str:
    """Validate a scenario config (TOML or JSON text); return it as JSON with defaults filled.

    Raises ValueError naming the offending key."""

def run_scenario(text: str, format: str) -> dict[str, Any]:
    """Run a scenario; return numpy arrays keyed as in ``vl_gym.Trajectory`` plus
    ``links``, ``walls``, ``metrics_json`` and ``config_json``. Raises ValueError on a bad config."""

def builtin_scenarios() -> dict[str, str]:
    """The paper's scenarios as ``{name: toml_text}``."""
