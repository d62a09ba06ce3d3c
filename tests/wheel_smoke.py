"""The package as a user installs it: run from a clean virtual environment holding only the wheel
(``make wheel-smoke``), outside the source tree.

    python tests/wheel_smoke.py --record EPISODE.npz   # with the source build: the seeded episode
    python tests/wheel_smoke.py --compare EPISODE.npz  # with the wheel: the same episode, and the rest

Checks ``gym.make`` and ``make_vec``, a seeded episode equal to the source build's, the SB3 vector
env training PPO for a few thousand steps, the pretrained policy on the paper's gallery (in Python
and as the Rust scenario ``gallery_learned``), and the command's ``--help``.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import sysconfig
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

import vl_gym


def episode() -> dict[str, np.ndarray]:
    """A seeded episode with seeded random actions: every observation and reward."""
    env = gym.make("vl_gym/Gallery-v0", difficulty=0.7)
    obs, _ = env.reset(seed=123)
    env.action_space.seed(7)
    rows, rewards = [obs], []
    for _ in range(300):
        obs, reward, terminated, truncated, _ = env.step(env.action_space.sample())
        rows.append(obs)
        rewards.append(reward)
        if terminated or truncated:
            obs, _ = env.reset()
            rows.append(obs)
    return {"obs": np.array(rows), "rewards": np.array(rewards)}


def check(ok: bool, what: str) -> None:
    print(("ok   " if ok else "FAIL ") + what, flush=True)
    if not ok:
        sys.exit(1)


def main() -> int:
    parser = argparse.ArgumentParser()
    group = parser.add_mutually_exclusive_group(required=True)
    group.add_argument("--record", type=Path)
    group.add_argument("--compare", type=Path)
    args = parser.parse_args()
    if args.record:
        np.savez(args.record, **episode())
        print(f"recorded the seeded episode with {vl_gym.__file__}")
        return 0
    start = time.perf_counter()
    installed = Path(sysconfig.get_paths()["platlib"]).resolve()
    check(installed in Path(vl_gym.__file__).resolve().parents, f"vl_gym imported from the wheel: {vl_gym.__file__}")
    env = gym.make("vl_gym/Gallery-v0")
    obs, _ = env.reset(seed=0)
    check(env.observation_space.contains(obs), "gym.make, reset")
    vec = gym.make_vec("vl_gym/Gallery-v0", num_envs=8, vectorization_mode="vector_entry_point")
    obs, _ = vec.reset(seed=0)
    vec.step(vec.action_space.sample())
    check(obs.shape[0] == 8, "gym.make_vec with the native vector env")
    want, got = np.load(args.compare), episode()
    same = all(np.array_equal(want[k], got[k]) for k in ("obs", "rewards"))
    check(same, f"a seeded episode equals the source build's ({len(got['rewards'])} steps)")

    from stable_baselines3 import PPO

    from vl_gym.sb3 import make_vec_env

    venv = make_vec_env("vl_gym/Gallery-v0", 8, seed=0)
    model = PPO("MlpPolicy", venv, n_steps=256, batch_size=512, seed=0, device="cpu")
    model.learn(total_timesteps=4096)
    check(model.num_timesteps >= 4096, f"PPO on the SB3 vector env, {model.num_timesteps} steps")
    policy = vl_gym.load_pretrained()
    nominal = {k: v for k, v in policy.env_config.items() if k not in ("gallery", "disturbances", "randomize")}
    env = vl_gym.GalleryEnv(config=nominal, gallery="paper")
    obs, _ = env.reset(seed=0)
    done, info, collisions = False, {}, 0
    while not done:
        obs, _, terminated, truncated, info = env.step(policy.predict(obs)[0])
        collisions += int(info["collisions"])
        done = terminated or truncated
    check(bool(info["success"]) and collisions == 0, "the pretrained policy passes the paper's gallery, no collision")
    tr = vl_gym.run_scenario("gallery_learned")
    check(tr.exit_time_s is not None and tr.metrics["wall_collisions"] == 0, "the learned planner's scenario, in Rust")
    command = shutil.which("vl-gym", path=str(Path(sys.executable).parent))
    help_text = subprocess.run([command, "--help"], capture_output=True, text=True, check=True).stdout
    check("evaluate" in help_text and "export" in help_text, "vl-gym --help")
    print(f"wheel smoke test passed in {time.perf_counter() - start:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
