"""Feature extractors for the policies a run trains (``policy_kwargs.features_extractor_class``
by name; a TOML file cannot hold a class).

``"stations"`` (:class:`StationPool`): each look-ahead station's two wall edges, with the
station's position along the heading and the env's other readings, go through one small
network shared by every station; its outputs' minimum and maximum over the stations, beside
the other readings, are the features. The planners' rules take a minimum over the stations
(the widest joint angle that fits, the speed that leaves time to fold), which a plain MLP over
the whole observation fits only roughly.
"""

from __future__ import annotations

from typing import Any

import torch as th
from gymnasium import spaces
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from torch import nn

from .train_config import activation as activation_class


class StationPool(BaseFeaturesExtractor):
    """``stations``: each station's (left, right) observation indices; ``station_m``: its position
    (m); ``hidden``, ``layers`` and ``activation``: the width, depth and activation of the shared
    station network."""

    def __init__(
        self,
        observation_space: spaces.Box,
        stations: list[list[int]],
        station_m: list[float],
        hidden: int = 64,
        layers: int = 2,
        activation: str = "tanh",
    ):
        n = observation_space.shape[0]
        taken = {i for pair in stations for i in pair}
        others = [i for i in range(n) if i not in taken]
        super().__init__(observation_space, 2 * hidden + len(others))
        self.register_buffer("station_idx", th.tensor(stations, dtype=th.long))
        self.register_buffer("other_idx", th.tensor(others, dtype=th.long))
        self.register_buffer("station_m", th.tensor(station_m, dtype=th.float32).unsqueeze(-1))
        act = activation_class(activation)
        deeper = [m for _ in range(layers - 1) for m in (nn.Linear(hidden, hidden), act())]
        self.encoder = nn.Sequential(nn.Linear(3 + len(others), hidden), act(), *deeper)

    def forward(self, obs: th.Tensor) -> th.Tensor:
        walls, rest = obs[:, self.station_idx], obs[:, self.other_idx]
        # The first layer on (walls, position, rest) of each station, the rest's share once.
        first, w = self.encoder[0], self.encoder[0].weight
        shared = (rest @ w[:, 3:].T + first.bias).unsqueeze(1)
        h = self.encoder[1:](walls @ w[:, :2].T + self.station_m * w[:, 2] + shared)
        return th.cat([h.min(1).values, h.max(1).values, rest], -1)


def station_kwargs(spec: dict[str, Any], hidden: int = 64, layers: int = 2, activation: str = "tanh") -> dict[str, Any]:
    """:class:`StationPool`'s arguments for an env of interface ``spec`` (``vl_gym.env_spec``)."""
    by_station: dict[int, list[int]] = {}
    for i, o in enumerate(spec["observation"]):
        if o["station_m"] is not None:
            by_station.setdefault(o["index"], []).append(i)
    stations = [by_station[k] for k in sorted(by_station)]
    station_m = [spec["observation"][pair[0]]["station_m"] for pair in stations]
    return {"stations": stations, "station_m": station_m, "hidden": hidden, "layers": layers, "activation": activation}


FEATURES = {"stations": StationPool}
