"""rl-zoo3 and the Ray Tune sweep, on tiny budgets; the rl-zoo3 hyperparameters against the TOML."""

import csv
import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[2]
ZOO_CONF = ROOT / "configs" / "train" / "rl_zoo3_ppo.yml"


def test_rl_zoo3_hyperparams_match_the_toml():
    """configs/train/rl_zoo3_ppo.yml says the same as configs/train/ppo_scratch.toml, key for key."""
    from vl_gym.lab.train_config import load_train_config

    cfg = load_train_config(ROOT / "configs" / "train" / "ppo_scratch.toml")
    assert cfg.imitation.iterations == 0  # rl-zoo3 has no imitation phase
    zoo = yaml.safe_load(ZOO_CONF.read_text())
    assert zoo["vl_gym/Gallery3Link-v0"] == zoo["vl_gym/Gallery-v0"]  # the linkage comes from the env id
    hp = dict(zoo["vl_gym/Gallery-v0"])
    assert hp.pop("n_envs") == cfg.num_envs
    assert hp.pop("n_timesteps") == cfg.total_timesteps
    assert hp.pop("env_kwargs") == cfg.env
    assert hp.pop("policy") == "MlpPolicy"  # what vl_gym.lab.train.build_model uses

    def python(key):  # rl-zoo3 evaluates these strings as Python
        return eval(hp.pop(key), {"__builtins__": {}, "dict": dict})

    norm = cfg.normalize
    assert python("normalize") == {"norm_obs": norm.obs, "norm_reward": norm.reward, "gamma": norm.gamma}
    algo_kwargs = dict(cfg.algo_kwargs)
    assert python("policy_kwargs") == algo_kwargs.pop("policy_kwargs")
    assert hp == algo_kwargs  # every other hyperparameter, and no more


@pytest.mark.slow
def test_rl_zoo3_hyperparams_load_and_train(tmp_path):
    hp = yaml.safe_load(ZOO_CONF.read_text())
    assert {"vl_gym/Gallery-v0", "vl_gym/Gallery3Link-v0"} <= set(hp)
    cmd = [
        sys.executable,
        "-m",
        "rl_zoo3.train",
        "--algo",
        "ppo",
        "--env",
        "vl_gym/Gallery3Link-v0",
        "--gym-packages",
        "vl_gym",
        "-conf",
        str(ZOO_CONF),
        "-n",
        "1024",
        "--eval-freq",
        "-1",
        "-f",
        str(tmp_path),
        "--seed",
        "0",
        "-params",
        "n_envs:2",
        "n_steps:256",
        "batch_size:128",
        # Episodes that end within a rollout, so that SB3 logs their success rate (from is_success).
        "--env-kwargs",
        "max_episode_steps:20",
    ]
    # rl-zoo3 leaves SB3's default log folder in the temp dir unless told where to put it.
    env = {**os.environ, "SB3_LOGDIR": str(tmp_path / "sb3_log")}
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=600, env=env)
    assert out.returncode == 0, out.stderr[-2000:]
    assert list(tmp_path.glob("ppo/*/vl_gym-Gallery3Link-v0.zip"))
    assert "success_rate" in out.stdout, out.stdout[-2000:]


def _tiny_sweep(tmp_path, address=None, adversarial=0, seeds=(0, 1)) -> list[dict]:
    from vl_gym.lab.sweep import sweep

    cfg = tmp_path / "sweep.toml"
    cfg.write_text(f"""
name = "tiny"
base = "{ROOT / "configs" / "train" / "dagger_gallery.toml"}"
cpus_per_trial = 1
[overrides]
total_timesteps = 1024
num_envs = 4
checkpoint_freq_steps = 100000
"algo_kwargs.n_steps" = 128
"algo_kwargs.batch_size" = 256
"algo_kwargs.n_epochs" = 1
"eval.freq_steps" = 100000
"eval.n_galleries" = 2
"imitation.iterations" = 1
"imitation.steps_per_iteration" = 256
"imitation.epochs" = 1
[grid]
seed = {list(seeds)}
[evaluate]
n_galleries = 1
difficulties = [0.5]
suite = ["paper", "early_neck"]
adversarial = {adversarial}
""")
    table = sweep(cfg, address=address, runs_dir=str(tmp_path / "runs"))
    rows = list(csv.DictReader(open(table)))
    assert sorted(r["seed"] for r in rows) == [str(s) for s in seeds]
    for key in ("suite/success", "random/success", "random/necks_d=0.5/success"):
        assert all(0.0 <= float(r[key]) <= 1.0 for r in rows), key
    assert all(r["time/vs_geometric"] != "" and r["paper/collisions"] in ("0.0", "1.0") for r in rows)
    assert "| suite/success | " in (table.parent / "results.md").read_text()
    # (Climbed galleries only where the policy passes some mutant to start from.)
    sets = ("suite", "random") + (("adversarial",) if adversarial else ())
    for key in [f"{s}/{p}" for s in sets for p in ("success", "geometric_success", "oracle_success")]:
        assert all(0.0 <= float(r[key]) <= 1.0 for r in rows), key
    if adversarial:  # said above the table, and its rows in it
        report = (table.parent / "trials" / "seed=0" / "report.md").read_text()
        assert report.index("Adversarial: ") < report.index("| galleries |") < report.index("| adversarial | learned")
    return rows


# The Ray tests share one worker (`--dist loadgroup`): `ray stop --force` ends every Ray
# session on the machine, the other test's too.
@pytest.mark.slow
@pytest.mark.xdist_group("ray")
def test_two_trial_local_sweep(tmp_path):
    pytest.importorskip("ray")
    _tiny_sweep(tmp_path, adversarial=2)


@pytest.mark.slow
@pytest.mark.xdist_group("ray")
def test_sweep_on_a_running_cluster(tmp_path):
    pytest.importorskip("ray")
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    ray = [sys.executable, "-m", "ray.scripts.scripts"]
    start = [
        *ray,
        "start",
        "--head",
        f"--port={port}",
        "--node-ip-address=127.0.0.1",
        "--num-cpus=2",
        "--include-dashboard=false",
        "--disable-usage-stats",
    ]
    subprocess.run(start, check=True, capture_output=True, timeout=120)
    try:
        _tiny_sweep(tmp_path, address=f"127.0.0.1:{port}", seeds=(0,))  # one trial: the address path
    finally:
        subprocess.run([*ray, "stop", "--force"], capture_output=True, timeout=120)


def test_mean_ci_over_seeds():
    from vl_gym.lab.sweep import mean_ci

    m, lo, hi = mean_ci([{"suite/success": v} for v in (1.0, 0.8, 0.9)], ["suite/success", "seed"])["suite/success"]
    # Student's t of 2 degrees of freedom, 4.302653 (two-sided 95 %).
    assert m == pytest.approx(0.9) and hi - m == pytest.approx(4.302653 * 0.1 / 3**0.5, rel=1e-6)
    assert m - lo == pytest.approx(hi - m, rel=1e-12)
