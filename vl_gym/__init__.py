"""vl-gym: virtual-linkage formation control, a Rust simulator behind Python.

The simulator reproduces "Reconfigurable Formation Control of Multi-Agents Using Virtual
Linkage Approach" (Applied Sciences 2018): agents are fitted into rigid virtual links joined
by virtual joints, and changing a joint angle reconfigures the formation. The Gymnasium
environments ``vl_gym/Gallery-v0`` and ``vl_gym/Gallery3Link-v0`` let a policy schedule the
formation's trajectory and joint angles through an obstacle gallery.
"""

import gymnasium

from ._core import __version__
from .certificate import check_gallery
from .config import ConfigError, build_env_config, memory_estimate, suite_galleries
from .envs import INFO_KEYS, GalleryEnv, GalleryVectorEnv, env_spec
from .policy import OnnxPolicy, load_pretrained
from .scenarios import Trajectory, builtin_scenarios, load_scenario, run_scenario

for _id, _kwargs in (("vl_gym/Gallery-v0", {}), ("vl_gym/Gallery3Link-v0", {"linkage": "3link"})):
    if _id not in gymnasium.registry:
        gymnasium.register(
            id=_id,
            entry_point="vl_gym.envs:GalleryEnv",
            vector_entry_point="vl_gym.envs:GalleryVectorEnv",
            kwargs=_kwargs,
        )

__all__ = [
    "INFO_KEYS",
    "ConfigError",
    "GalleryEnv",
    "GalleryVectorEnv",
    "OnnxPolicy",
    "Trajectory",
    "__version__",
    "build_env_config",
    "check_gallery",
    "env_spec",
    "load_pretrained",
    "builtin_scenarios",
    "load_scenario",
    "memory_estimate",
    "run_scenario",
    "suite_galleries",
]
