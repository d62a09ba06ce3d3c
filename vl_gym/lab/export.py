"""A trained policy's deterministic action as an ONNX graph (``vl-gym export``), and a runner for it.

    vl-gym export --model runs/<name>/model.zip --out policy.onnx

The graph maps raw observations ``obs`` (float32, ``[batch, n_obs]``) to the action SB3's
``predict(obs, deterministic=True)`` takes after the run's ``VecNormalize``: the observation
normalisation (``(obs - mean) * scale``, clipped), the station network of a ``"stations"``
features extractor (:mod:`vl_gym.lab.networks`), the policy network's layers and the action's
bounds (PPO's clip; SAC's tanh and rescale) are its nodes, built here from the weights. These
operators (and float32 tensors; int64 for Reshape's shapes) are all the simulator's reader of
the graph runs (``src/plan/onnx.rs``): a new one is added in both places. The env config the policy was trained
with (every key, as ``vl_gym.build_env_config`` resolves it) is in the graph's metadata, so the file
alone is enough to fly it: :class:`vl_gym.policy.OnnxPolicy` runs it with ONNX Runtime and no torch.
An export checks itself: the graph's actions against SB3's on observations of the policy's own
episodes.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from .. import __version__, build_env_config
from ..config import config_error
from ..policy import ENV_CONFIG_KEY, OnnxPolicy
from .evaluate import LearnedPolicy

OPSET = 17


def _layers(modules, out: list[tuple[str, Any]]) -> None:
    """The torch ``modules`` (a Sequential or a layer) as ``(op, params)`` rows into ``out``."""
    import torch.nn as nn

    for m in modules if isinstance(modules, nn.Sequential) else [modules]:
        if isinstance(m, nn.Sequential):
            _layers(m, out)
        elif isinstance(m, nn.Linear):
            bias = m.bias.detach().numpy() if m.bias is not None else np.zeros(m.out_features, np.float32)
            out.append(("Gemm", (m.weight.detach().numpy(), bias)))
        elif isinstance(m, (nn.Tanh, nn.ReLU, nn.Sigmoid)):
            out.append(({nn.Tanh: "Tanh", nn.ReLU: "Relu", nn.Sigmoid: "Sigmoid"}[type(m)], None))
        elif isinstance(m, nn.LeakyReLU):
            out.append(("LeakyRelu", m.negative_slope))
        elif isinstance(m, nn.ELU):
            out.append(("Elu", m.alpha))
        elif not isinstance(m, nn.Identity):
            raise config_error("--model", f"cannot export a {type(m).__name__} layer (Linear and activations only)")


def _network(policy: LearnedPolicy):
    """The features extractor (``None``: the observation itself), the layers from its features
    to the network's output, and how that output becomes the action: ``"clip"`` (PPO: SB3 clips
    to the bounds) or ``"squash"`` (SAC: tanh, then rescaled to the bounds)."""
    from stable_baselines3.common.torch_layers import FlattenExtractor

    from .networks import StationPool

    algo, p = policy.train_config.algo, policy.model.policy
    extractor = p.actor.features_extractor if algo == "sac" else p.pi_features_extractor
    if not isinstance(extractor, (FlattenExtractor, StationPool)):
        raise config_error("--model", f"cannot export a {type(extractor).__name__} features extractor")
    extractor = extractor if isinstance(extractor, StationPool) else None
    layers: list[tuple[str, Any]] = []
    if algo == "sac":
        if p.actor.use_sde:
            raise config_error("--model", "cannot export a SAC actor with gSDE")
        _layers(p.actor.latent_pi, layers)
        _layers(p.actor.mu, layers)
        return extractor, layers, "squash"
    if algo != "ppo":
        raise config_error("--model", f"cannot export a {algo.upper()} model (PPO and SAC)")
    _layers(p.mlp_extractor.policy_net, layers)
    _layers(p.action_net, layers)
    return extractor, layers, "clip"


def onnx_graph(policy: LearnedPolicy):
    """The ONNX model of ``policy``'s deterministic action (see the module's docstring)."""
    import onnx
    from onnx import TensorProto, helper, numpy_helper

    n_obs = policy.model.observation_space.shape[0]
    space = policy.model.action_space
    nodes, inits = [], []

    def const(name: str, value) -> str:
        inits.append(numpy_helper.from_array(np.asarray(value, np.float32), name))
        return name

    def ints(name: str, value) -> str:
        inits.append(numpy_helper.from_array(np.asarray(value, np.int64), name))
        return name

    def node(op: str, inputs: list[str], **attrs) -> str:
        out = f"{op.lower()}_{len(nodes)}"
        nodes.append(helper.make_node(op, inputs, [out], **attrs))
        return out

    x = "obs"
    vn = policy.vec_normalize
    if vn is not None and vn.norm_obs:
        rms = vn.obs_rms
        scale = 1.0 / np.sqrt(rms.var + vn.epsilon)
        x = node("Sub", [x, const("obs_mean", rms.mean)])
        x = node("Mul", [x, const("obs_scale", scale)])
        x = node("Clip", [x, const("obs_low", -vn.clip_obs), const("obs_high", vn.clip_obs)])

    def run(layers: list[tuple[str, Any]], x: str, name: str) -> str:
        for i, (op, params) in enumerate(layers):
            if op == "Gemm":
                x = node("Gemm", [x, const(f"{name}w{i}", params[0]), const(f"{name}b{i}", params[1])], transB=1)
            elif op in ("LeakyRelu", "Elu"):
                x = node(op, [x], alpha=float(params))
            else:
                x = node(op, [x])
        return x

    extractor, layers, tail = _network(policy)
    if extractor is not None:
        # The station network's first layer, for every station at once, is one Gemm of the
        # observation (each station's rows read its walls and the rest; its position goes into
        # the bias); then stations are rows (Reshape), the rest of the network runs on them, and
        # its outputs' least and most over the stations are joined to the rest of the observation.
        first = extractor.encoder[0]
        w, b = first.weight.detach().numpy(), first.bias.detach().numpy()
        stations, others = extractor.station_idx.numpy(), extractor.other_idx.numpy()
        positions = extractor.station_m.numpy()[:, 0]
        hidden = w.shape[0]
        wide, bias = np.zeros((len(stations) * hidden, n_obs), np.float32), np.zeros(len(stations) * hidden, np.float32)
        for j, (left, right) in enumerate(stations):
            rows = slice(j * hidden, (j + 1) * hidden)
            wide[rows, left], wide[rows, right], wide[rows, others] = w[:, 0], w[:, 1], w[:, 3:]
            bias[rows] = b + positions[j] * w[:, 2]
        rest = node("Gemm", [x, const("pick_rest", np.eye(n_obs, dtype=np.float32)[others])], transB=1)
        h = node("Gemm", [x, const("station_w", wide), const("station_b", bias)], transB=1)
        h = node("Reshape", [h, ints("station_rows", [-1, hidden])])
        deeper: list[tuple[str, Any]] = []
        _layers(extractor.encoder[1:], deeper)
        h = run(deeper, h, "station_")
        h = node("Reshape", [h, ints("station_table", [-1, len(stations), hidden])])
        least, most = node("ReduceMin", [h], axes=[1], keepdims=0), node("ReduceMax", [h], axes=[1], keepdims=0)
        x = node("Concat", [least, most, rest], axis=1)
    x = run(layers, x, "")
    low, high = space.low.astype(np.float32), space.high.astype(np.float32)
    if tail == "clip":
        x = node("Max", [node("Min", [x, const("act_high", high)]), const("act_low", low)])
    else:  # SB3's unscale_action of the tanh-squashed mean: low + 0.5 (a + 1) (high - low)
        x = node("Add", [node("Tanh", [x]), const("one", 1.0)])
        x = node("Mul", [node("Mul", [x, const("half", 0.5)]), const("act_range", high - low)])
        x = node("Add", [x, const("act_low", low)])
    nodes[-1].output[0] = "action"
    graph = helper.make_graph(
        nodes,
        "vl_gym_policy",
        [helper.make_tensor_value_info("obs", TensorProto.FLOAT, ["batch", n_obs])],
        [helper.make_tensor_value_info("action", TensorProto.FLOAT, ["batch", space.shape[0]])],
        inits,
    )
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", OPSET)], producer_name="vl-gym")
    model.ir_version = 8  # readable by ONNX Runtime releases of the last years
    env = build_env_config(None, **policy.train_config.env)
    for key, value in {
        ENV_CONFIG_KEY: json.dumps(env),
        "vl_gym.algo": policy.train_config.algo,
        "vl_gym.version": __version__,
    }.items():
        model.metadata_props.append(onnx.StringStringEntryProto(key=key, value=value))
    onnx.checker.check_model(model)
    return model


def episode_observations(policy, env_config: dict[str, Any], n: int, num_envs: int = 8, seed: int = 0) -> np.ndarray:
    """``n`` raw observations of ``policy`` flying ``num_envs`` envs of ``env_config`` (episodes that
    end restart on new galleries)."""
    from .. import GalleryVectorEnv

    vec = GalleryVectorEnv(num_envs, config=env_config)
    obs, _ = vec.reset(seed=seed)
    rows = []
    while sum(len(r) for r in rows) < n:
        rows.append(obs.copy())
        obs, *_ = vec.step(policy.predict(obs, deterministic=True)[0])
    vec.close()
    return np.concatenate(rows)[:n]


def export(model_path: str | Path, out: str | Path, check_observations: int = 1024) -> dict[str, Any]:
    """Write ``model_path``'s deterministic action to ``out`` as ONNX; check the graph's actions
    against SB3's on ``check_observations`` observations of the policy's own episodes and return
    what was written and the largest difference."""
    import onnx

    policy = LearnedPolicy(model_path)
    onnx.save(onnx_graph(policy), str(out))
    runner = OnnxPolicy(out)
    obs = episode_observations(policy, runner.env_config, check_observations)
    diff = float(np.abs(runner.predict(obs)[0] - policy.predict(obs)[0]).max())
    return {
        "out": str(out),
        "bytes": Path(out).stat().st_size,
        "observations": int(obs.shape[1]),
        "actions": int(policy.model.action_space.shape[0]),
        "checked": int(obs.shape[0]),
        "max_abs_difference": diff,
    }
