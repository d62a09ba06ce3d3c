"""vl-gym: virtual-linkage formation control, a Rust simulator behind Python.

The simulator reproduces "Reconfigurable Formation Control of Multi-Agents Using Virtual
Linkage Approach" (Applied Sciences 2018): agents are fitted into rigid virtual links joined
by virtual joints, and changing a joint angle reconfigures the formation.
"""

from ._core import __version__
from .scenarios import Trajectory, builtin_scenarios, load_scenario, run_scenario

__all__ = ["Trajectory", "__version__", "builtin_scenarios", "load_scenario", "run_scenario"]
