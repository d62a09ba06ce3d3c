"""Type stubs for the Rust extension module ``vl_gym._core``."""

from typing import Any, final

import numpy as np

__all__ = [
    "__version__",
    "ConfigError",
    "load_scenario",
    "run_scenario",
    "builtin_scenarios",
    "default_env_config",
    "env_config",
    "env_spec",
    "memory_estimate",
    "constants",
    "check_gallery",
    "named_linkages",
    "paper_schedule",
    "suite_galleries",
    "onnx_actions",
    "onnx_flight",
    "INFO_KEYS",
    "GalleryEnv",
    "VecEnv",
    "Planner",
]

__version__: str

def load_scenario(text: str, format: str) -> str:
    """Validate a scenario config (TOML or JSON text); return it as JSON with defaults filled.

    Raises ValueError naming the offending key."""

def run_scenario(text: str, format: str) -> dict[str, Any]:
    """Run a scenario; return numpy arrays keyed as in ``vl_gym.Trajectory`` plus
    ``links``, ``walls``, ``metrics_json`` and ``config_json``. Raises ValueError on a bad config."""

def builtin_scenarios() -> dict[str, str]:
    """The paper's scenarios as ``{name: toml_text}``."""

def default_env_config() -> str:
    """The gallery environment's default config as JSON."""

def env_config(config_json: str) -> str:
    """Validate an env config (no env built); return it as JSON with every default filled.

    Raises ConfigError naming the offending key."""

def memory_estimate(config_json: str, num_envs: int) -> float:
    """The bytes a batch of ``num_envs`` envs of a config allocates, as the memory budget estimates."""

def env_spec(config_json: str) -> dict[str, Any]:
    """The env's interface for a config, without building an env: ``observation`` and
    ``action`` (one dict per value: name, label, index, station_m, unit, doc, low, high),
    ``observation_names``, ``info`` ((name, dtype, unit, doc) tuples in write order),
    ``env_step_s``, ``max_episode_steps``, ``stations_m``, ``n_joints``, ``theta_min_rad``
    and ``passable_half_width_m``."""

def check_gallery(config_json: str, check_json: str, seed: int) -> str:
    """The passability certificate of the env config's gallery (a random one drawn with
    ``seed``) for its formation, as JSON. Raises ConfigError naming the offending key."""

def constants() -> dict[str, Any]:
    """The generator's ``families`` and the clearance queries' ``query_reach_m``."""

def named_linkages() -> dict[str, str]:
    """The named formations as ``{name: linkage JSON}``."""

def paper_schedule() -> dict[str, Any]:
    """The paper's gallery schedule: ``speed_mps`` and ``theta_keyframes_deg`` ([t_s, deg] pairs)."""

def onnx_actions(path: str, obs: np.ndarray) -> np.ndarray:
    """The actions of an exported policy (``vl-gym export``) for each observation row, run by the
    Rust runtime (tract)."""

def onnx_flight(path: str, config_json: str, seed: int) -> dict[str, Any]:
    """One episode of the env config from ``seed`` flown by an exported policy, in Rust:
    ``{"obs": rows, "actions": rows, "terminated": bool}``."""

def suite_galleries() -> dict[str, str]:
    """The hand-designed benchmark galleries as ``{name: description}``."""

class ConfigError(ValueError):
    """A bad config value, argument or input; ``key`` names the config key at fault (may be empty)."""

    key: str

INFO_KEYS: list[str]

@final
class GalleryEnv:
    """One gallery episode; outputs are written into the arrays passed in."""

    def __new__(cls, config_json: str, seed: int | None = None) -> GalleryEnv: ...
    @property
    def observation_dim(self) -> int: ...
    @property
    def action_dim(self) -> int: ...
    def half_span(self, theta: float) -> float: ...
    def reset(
        self, obs: np.ndarray, info: np.ndarray, seed: int | None = None, gallery_json: str | None = None
    ) -> None: ...
    def step(self, action: np.ndarray, obs: np.ndarray, info: np.ndarray) -> tuple[float, bool, bool]:
        """Raises ValueError on a non-finite action or one of the wrong length, and
        gymnasium.error.ResetNeeded before a reset or after the episode ended (state unchanged)."""
    def course(self) -> dict[str, Any]: ...
    def state(self) -> dict[str, Any]: ...
    def corridor(self, step_m: float = 0.02, reach_m: float = 3.0) -> dict[str, np.ndarray]:
        """The free corridor every step_m along the centre line: s, lo, hi (offsets + left, m)."""
    def render(self, width: int, height: int, span_m: float) -> np.ndarray: ...

@final
class VecEnv:
    """A batch of gallery episodes stepped on the calling thread and worker threads, with the GIL released."""

    def __new__(
        cls, config_json: str, num_envs: int, num_threads: int = 0, autoreset_mode: str = "next_step"
    ) -> VecEnv: ...
    @property
    def num_envs(self) -> int: ...
    @property
    def num_threads(self) -> int: ...
    @property
    def observation_dim(self) -> int: ...
    @property
    def action_dim(self) -> int: ...
    def reset(
        self,
        seeds: list[int | None],
        obs: np.ndarray,
        info: np.ndarray,
        mask: np.ndarray | None = None,
        gallery_json: str | None = None,
    ) -> None: ...
    def set_courses(self, gallery_json: str | None = None) -> None: ...
    def step(
        self,
        actions: np.ndarray,
        obs: np.ndarray,
        rewards: np.ndarray,
        terminated: np.ndarray,
        truncated: np.ndarray,
        info: np.ndarray,
        final_obs: np.ndarray,
        final_info: np.ndarray,
        has_final: np.ndarray,
    ) -> None: ...
    def course(self, index: int) -> dict[str, Any]: ...
    def state(self, index: int) -> dict[str, Any]: ...
    def corridor(self, index: int, step_m: float = 0.02, reach_m: float = 3.0) -> dict[str, np.ndarray]: ...
    def render(self, index: int, width: int, height: int, span_m: float) -> np.ndarray: ...

@final
class Planner:
    """An analytic planner ("paper", "geometric", "centreline" or "oracle") for the envs of one config."""

    def __new__(cls, config_json: str, kind: str, settings_json: str = "{}") -> Planner: ...
    @property
    def settings_json(self) -> str: ...
    @property
    def needs_env(self) -> bool: ...
    def act(
        self, obs: np.ndarray, env: GalleryEnv | VecEnv | None = None, active: np.ndarray | None = None
    ) -> np.ndarray:
        """Actions [B, act_dim] (float32) for observations [B, obs_dim] (float64), row i from env i;
        with ``active`` [B] (bool), only its rows (the others: zeros, not planned)."""
