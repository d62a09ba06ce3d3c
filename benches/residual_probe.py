"""Does a student that learns corrections to GeometricPlanner imitate its teacher better than one
that learns the whole action? Two DAgger students side by side, built the same way but for that:
a plain one (action = net(obs)) and a residual one (action = GeometricPlanner's + net(obs)), both
taught by CentreLinePlanner at the default run's 4.5 cm, on the default run's env and generator
with the swept reading (``sensing.sweep_m = 0.02``), nominal, without mutants; then both flown on
the student-gap tuning set (``benches/student_gap.py``), GeometricPlanner beside them. A probe of
the idea, not the training path: its own small DAgger loop, an MLP of the default run's size.

    .venv/bin/python benches/residual_probe.py [--iterations 10] [--seed 0]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch as th
from student_gap import BASE, score, tuning_set

from vl_gym.baselines import CentreLinePlanner, GeometricPlanner
from vl_gym.lab.evaluate import nominal
from vl_gym.lab.train_config import load_train_config
from vl_gym.sb3 import make_vec_env


class Student:
    """An MLP on standardised observations; with ``residual``, added to GeometricPlanner's action."""

    def __init__(self, n_obs: int, n_act: int, residual: bool, seed: int):
        th.manual_seed(seed)
        layers = [th.nn.Linear(n_obs, 256), th.nn.Tanh(), th.nn.Linear(256, 256), th.nn.Tanh()]
        self.net = th.nn.Sequential(*layers, th.nn.Linear(256, n_act))
        self.residual, self.mean, self.std = residual, np.zeros(n_obs), np.ones(n_obs)

    def base(self, geo: GeometricPlanner, raw: np.ndarray) -> np.ndarray:
        return geo.predict(raw)[0] if self.residual else np.zeros((len(raw), self.net[-1].out_features))

    def inputs(self, raw: np.ndarray) -> th.Tensor:
        return th.as_tensor(np.clip((raw - self.mean) / self.std, -10, 10), dtype=th.float32)

    def act(self, geo: GeometricPlanner, raw: np.ndarray) -> np.ndarray:
        with th.no_grad():
            return np.clip(self.base(geo, raw) + self.net(self.inputs(raw)).numpy(), -1, 1)


class Flying:
    """A student as a policy of one env batch (``predict`` as the planners have it)."""

    def __init__(self, student: Student, env):
        self.student, self.geo = student, GeometricPlanner(env)

    def predict(self, obs, deterministic: bool = True):
        return self.student.act(self.geo, np.atleast_2d(obs)).astype(np.float32), None


def dagger(student: Student, env_config: dict, iterations: int, seed: int, steps: int = 40_000) -> None:
    env = make_vec_env(64, seed=seed, config=env_config)
    teacher, geo = CentreLinePlanner(env, margin_m=0.045), GeometricPlanner(env)
    rng = np.random.default_rng(seed)
    opt = th.optim.Adam(student.net.parameters(), lr=1e-3)
    raw, xs, ys = env.reset(), [], []
    for it in range(iterations):
        t0, beta, episodes, passed = time.perf_counter(), 0.5**it, 0, 0
        for _ in range(steps // env.num_envs):
            label = teacher.predict(raw)[0]
            xs.append(raw.copy())
            ys.append(label - student.base(geo, raw))
            mine = np.clip(student.act(geo, raw) + 0.1 * rng.standard_normal(label.shape), -1, 1)
            act = np.where((rng.random(len(raw)) < beta)[:, None], label, mine).astype(np.float32)
            raw, _, dones, infos = env.step(act)
            episodes += int(dones.sum())
            passed += sum(bool(infos[i].get("is_success")) for i in np.flatnonzero(dones))
        x, y = np.concatenate(xs), np.concatenate(ys)
        if it == 0:
            student.mean, student.std = x.mean(axis=0), x.std(axis=0) + 1e-6
        tx, ty = student.inputs(x), th.as_tensor(y, dtype=th.float32)
        scale = 1.0 / th.clamp(ty.std(dim=0), min=0.05)
        for _ in range(4 * steps // 512):
            i = th.as_tensor(rng.integers(0, len(x), 512))
            loss = (((student.net(tx[i]) - ty[i]) * scale) ** 2).mean()
            opt.zero_grad()
            loss.backward()
            opt.step()
        print(
            f"  {'residual' if student.residual else 'plain'} {it + 1}/{iterations}: expert share {beta:.2f}, "
            f"success {passed / max(episodes, 1):.2f} of {episodes}, loss {loss.item():.4f}, "
            f"{time.perf_counter() - t0:.0f} s",
            flush=True,
        )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--iterations", type=int, default=10)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    th.set_num_threads(2)
    cfg = load_train_config(BASE)
    train_env = nominal(cfg.env)
    train_env["sensing"] = {**train_env["sensing"], "sweep_m": 0.02}
    galleries = tuning_set(train_env)
    print("| planner | suite (30) | random (60) | mutants (100) | time / bound (suite, random) |")
    print("|---|---:|---:|---:|---:|")
    print(f"| GeometricPlanner | {score(GeometricPlanner, train_env, galleries)} |", flush=True)
    probe = make_vec_env(1, config=train_env)
    n_obs, n_act = probe.observation_space.shape[0], probe.action_space.shape[0]
    for residual in (False, True):
        student = Student(n_obs, n_act, residual, args.seed)
        dagger(student, train_env, args.iterations, args.seed)
        name = "residual on GeometricPlanner" if residual else "plain"
        print(f"| student, {name} | {score(lambda env: Flying(student, env), train_env, galleries)} |", flush=True)


if __name__ == "__main__":
    main()
