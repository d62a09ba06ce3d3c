"""Bad arguments to ``vl-gym``: a one-line error naming them (exit code 2, no traceback), raised
before any work; missing folders of output paths are created before the work starts."""

import json
import sys

import pytest

import vl_gym.cli.reproduce
import vl_gym.cli.simulate
import vl_gym.lab.bench
import vl_gym.lab.evaluate
import vl_gym.lab.rollout
import vl_gym.lab.train
import vl_gym.lab.train_config
from vl_gym import cli


def _fails(capsys, argv: list[str], *names: str) -> str:
    """Run ``vl-gym argv``: exit code 2 and one error line naming each of ``names``."""
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and err.count("\n") == 1, err
    assert err.startswith(f"vl-gym {argv[0]}: error: "), err
    for name in names:
        assert name in err, err
    return err


def _never(*args, **kwargs):
    pytest.fail("the work started before the arguments were checked")


@pytest.fixture
def no_work(monkeypatch):
    """Fail the test if training, evaluation, a simulation or a benchmark starts."""
    for module, name in (
        (vl_gym.lab.train, "make_envs"),
        (vl_gym.lab.rollout, "run_batch"),
        (vl_gym.cli.simulate, "run_scenario"),
        (vl_gym.cli.reproduce, "run_scenario"),
        (vl_gym.lab.bench, "run"),
    ):
        monkeypatch.setattr(module, name, _never)
    monkeypatch.setitem(sys.modules, "ray", None)  # importing Ray (to sweep) fails too


# --- train


@pytest.mark.parametrize(
    "lines, names",
    [
        # An unknown SB3 keyword (was TypeError: PPO.__init__() got an unexpected keyword argument).
        (["[algo_kwargs]", "not_a_kwarg = 1"], ["algo_kwargs.not_a_kwarg", "not an argument of PPO", "n_steps"]),
        (["algo = 'sac'", "[algo_kwargs]", "n_steps_typo = 1"], ["algo_kwargs.n_steps_typo", "SAC", "buffer_size"]),
        (["[algo_kwargs]", "policy_kwargs = { bogus = 1 }"], ["algo_kwargs.policy_kwargs.bogus", "net_arch"]),
        (["[algo_kwargs]", "policy_kwargs = 3"], ["algo_kwargs.policy_kwargs: must be a table"]),
        (["[algo_kwargs]", "seed = 3"], ["algo_kwargs.seed: set by the training run", "top-level seed"]),
        (["[algo_kwargs]", "learning_rate = '3e-4'"], ["algo_kwargs.learning_rate: must be a number"]),
        # Was a RuntimeError from torch.
        (["device = 'tpu'"], ["device: must be", "'tpu'"]),
        (["device = 1"], ["device: must be a string"]),
        # Wrong kinds of value: were TypeErrors (or an error of numpy's) at various depths.
        (["seed = 'x'"], ["seed: must be an integer, got 'x'"]),
        (["seed = -1"], ["seed: must be in [0, 2**32 - 1]"]),
        (["env = 1"], ["env: must be a table"]),
        (["algo_kwargs = 1"], ["algo_kwargs: must be a table"]),
        (["normalize = 1"], ["normalize: must be a table"]),
        (["imitation = 3"], ["imitation: must be a table"]),
        (["[normalize]", "obs = 'yes'"], ["normalize.obs: must be true or false"]),
        (["[normalize]", "gamma = 'x'"], ["normalize.gamma: must be a number"]),
        (["[eval]", "seed = 'x'"], ["eval.seed: must be an integer"]),
        (["name = 1"], ["name: must be a string"]),
    ],
)
def test_train_config_errors_name_the_key(tmp_path, capsys, no_work, lines, names):
    config = tmp_path / "bad.toml"
    config.write_text("\n".join(lines) + "\n")
    _fails(capsys, ["train", "--config", str(config), "--runs-dir", str(tmp_path / "runs")], *names)
    assert not (tmp_path / "runs").exists()


def test_train_argument_errors(tmp_path, capsys, no_work):
    runs = ["--runs-dir", str(tmp_path / "runs")]
    _fails(capsys, ["train", "--config", str(tmp_path / "missing.toml")], "config: no such file", "missing.toml")
    _fails(capsys, ["train", "--seed", "-1", *runs], "seed")
    _fails(capsys, ["train", "--resume", str(tmp_path / "nope.zip"), *runs], "--resume: no such file", "nope.zip")
    (tmp_path / "notes.zip").write_text("not a checkpoint")
    _fails(capsys, ["train", "--resume", str(tmp_path / "notes.zip"), *runs], "--resume: cannot load", "notes.zip")
    assert not (tmp_path / "runs").exists()
    (tmp_path / "file").write_text("")
    _fails(capsys, ["train", "--runs-dir", str(tmp_path / "file")], "runs_dir: cannot create folder")


def test_resuming_a_model_of_another_env_is_refused_before_writing(tmp_path, capsys, no_work):
    from stable_baselines3 import PPO

    from vl_gym.sb3 import GallerySB3VecEnv

    PPO("MlpPolicy", GallerySB3VecEnv(1, linkage="3link"), n_steps=8).save(tmp_path / "three_links.zip")
    runs = ["--runs-dir", str(tmp_path / "runs")]
    _fails(capsys, ["train", "--resume", str(tmp_path / "three_links.zip"), *runs], "--resume:", "acts (5,)")
    assert not (tmp_path / "runs").exists()


def test_train_refuses_a_device_this_machine_lacks(tmp_path, capsys, no_work):
    import torch

    if torch.cuda.is_available():
        pytest.skip("this machine has CUDA")
    _fails(capsys, ["train", "--config", _config(tmp_path, "device = 'cuda'"), "--runs-dir", str(tmp_path)], "device")


def test_sb3_refusals_are_errors_naming_algo_kwargs():
    """What the signature cannot tell (SB3's own checks) is refused when the model is built, before training."""
    from vl_gym.sb3 import make_vec_env

    cfg = vl_gym.lab.train_config.load_train_config(None, algo_kwargs={"batch_size": 1})
    env = make_vec_env("vl_gym/Gallery-v0", 2, seed=0)
    with pytest.raises(ValueError, match="algo_kwargs: PPO refuses them: `batch_size` must be greater than 1"):
        vl_gym.lab.train.build_model(cfg, env, None)


def _config(tmp_path, *lines: str) -> str:
    path = tmp_path / "c.toml"
    path.write_text("\n".join(lines) + "\n")
    return str(path)


# --- evaluate


@pytest.mark.parametrize(
    "argv, names",
    [
        (["--difficulties", "2"], ["--difficulties: must be numbers, each in [0, 1]"]),
        (["--difficulties=-0.5,1"], ["--difficulties"]),
        (["--difficulties", "nan"], ["--difficulties"]),
        (["--difficulties", "0,,1"], ["--difficulties: expected numbers separated by commas"]),
        (["--n-galleries", "0"], ["--n-galleries: must be a positive integer"]),
        (["--adversarial", "-1"], ["--adversarial: must be an integer in [0, 100000]"]),
        (["--model", "missing/model.zip"], ["--model: no such file 'missing/model.zip'"]),
    ],
)
def test_evaluate_arguments_are_checked_before_any_episode(capsys, no_work, argv, names):
    _fails(capsys, ["evaluate", *argv], *names)


def test_evaluate_model_that_is_no_model(tmp_path, capsys, no_work):
    (tmp_path / "model.zip").write_text("not a zip")
    _fails(capsys, ["evaluate", "--model", str(tmp_path / "model.zip")], "--model: cannot load", "as a PPO model")
    _fails(capsys, ["evaluate", "--model", str(tmp_path)], "--model: no such file")  # a folder


def test_evaluate_creates_its_output_folders_first(tmp_path, capsys, monkeypatch):
    out, js = tmp_path / "a" / "out", tmp_path / "b" / "c" / "e.json"

    def evaluate(model, n_galleries, difficulties, out_dir, json_path, adversarial, progress):
        assert out_dir.is_dir() and json_path.parent.is_dir()
        assert progress is None, "a bar if stderr is a terminal"

    monkeypatch.setattr(vl_gym.lab.evaluate, "evaluate", evaluate)
    assert cli.main(["evaluate", "--out", str(out), "--json", str(js)]) == 0
    (tmp_path / "file").write_text("")
    _fails(capsys, ["evaluate", "--out", str(tmp_path / "file")], "--out: ", "is a file, not a folder")
    _fails(capsys, ["evaluate", "--json", str(tmp_path)], "--json: ", "is a folder, not a file")


# --- simulate, reproduce, bench


def test_simulate_plot_folder_is_created_before_the_run(tmp_path, capsys, monkeypatch):
    png = tmp_path / "missing_dir" / "x.png"

    def simulate(config, plot):
        assert png.parent.is_dir()

    monkeypatch.setattr(vl_gym.cli.simulate, "simulate", simulate)
    assert cli.main(["simulate", "circle_5", "--plot", str(png)]) == 0


def test_simulate_bad_plot_paths(tmp_path, capsys, no_work):
    _fails(capsys, ["simulate", "circle_5", "--plot", str(tmp_path / "x.foo")], "--plot: ", ".png")
    (tmp_path / "file").write_text("")
    _fails(capsys, ["simulate", "circle_5", "--plot", str(tmp_path / "file" / "x.png")], "--plot: ", "is a file")


def test_simulate_missing_config(tmp_path, capsys):
    _fails(capsys, ["simulate", str(tmp_path / "missing.toml")], "missing.toml", "does not exist")


def test_reproduce_out_folder(tmp_path, capsys, monkeypatch):
    calls = []
    monkeypatch.setattr(vl_gym.cli.reproduce, "reproduce", lambda out, progress: calls.append((out.is_dir(), progress)))
    assert cli.main(["reproduce", "--out", str(tmp_path / "missing" / "dir")]) == 0
    assert cli.main(["reproduce", "--out", str(tmp_path / "missing" / "dir"), "--no-progress"]) == 0
    assert calls == [(True, None), (True, False)]
    calls.clear()
    (tmp_path / "file").write_text("")
    _fails(capsys, ["reproduce", "--out", str(tmp_path / "file")], "--out: ", "is a file, not a folder")
    _fails(capsys, ["reproduce", "--out", str(tmp_path / "file" / "sub")], "--out: cannot create folder")
    assert calls == []


def test_bench_output_paths_are_checked_before_benchmarking(tmp_path, capsys, monkeypatch):
    js, png = tmp_path / "missing" / "x.json", tmp_path / "other" / "b.png"

    def run(quick, seconds, sb3):
        assert js.parent.is_dir() and png.parent.is_dir()
        return {"ratios": {"r": 2.0}}

    monkeypatch.setattr(vl_gym.lab.bench, "run", run)
    monkeypatch.setattr(vl_gym.lab.bench, "plot", lambda result, path: None)
    assert cli.main(["bench", "--json", str(js), "--plot", str(png)]) == 0
    assert json.loads(js.read_text()) == {"ratios": {"r": 2.0}}
    monkeypatch.setattr(vl_gym.lab.bench, "run", _never)
    _fails(capsys, ["bench", "--json", str(tmp_path)], "--json: ", "is a folder")
    _fails(capsys, ["bench", "--plot", str(tmp_path / "b.txt")], "--plot: ", ".png")
    _fails(capsys, ["bench", "--seconds", "inf"], "--seconds: must be > 0 and finite")


# --- sweep


@pytest.mark.parametrize(
    "lines, names",
    [
        (["[grid]", "seed = [0]", "[evaluate]", "difficulties = [2]"], ["evaluate.difficulties"]),
        (["[grid]", "seed = [0]", "[evaluate]", "n_gallery = 3"], ["evaluate.n_gallery: unknown key"]),
        (["[grid]", "seed = [0]", "[evaluate]", "n_galleries = 0"], ["evaluate.n_galleries"]),
        (["[grid]", "seed = [0]", "[evaluate]", "suite = ['nope']"], ["evaluate.suite", "s_bend"]),
        (["cpus_per_trial = '2'", "[grid]", "seed = [0]"], ["cpus_per_trial: must be a positive integer"]),
        (["grid = 3"], ["grid: must be a table"]),
        (["[grid]", "'seed.x' = [0]"], ["seed.x: seed is not a table"]),
        (["[grid]", "'algo_kwargs.lerning_rate' = [1e-4]"], ["algo_kwargs.lerning_rate: not an argument of PPO"]),
        (["[grid]", "device = ['tpu']"], ["device: must be"]),
    ],
)
def test_sweep_configs_are_checked_before_ray_starts(tmp_path, capsys, no_work, lines, names):
    (tmp_path / "base.toml").write_text("total_timesteps = 64\n")
    config = _config(tmp_path, "base = 'base.toml'", *lines)
    _fails(capsys, ["sweep", "--config", config, "--runs-dir", str(tmp_path / "runs")], *names)


def test_sweep_base_must_exist(tmp_path, capsys, no_work):
    config = _config(tmp_path, "base = 'nope.toml'", "[grid]", "seed = [0]")
    _fails(capsys, ["sweep", "--config", config], "base: file", "nope.toml", "does not exist")


# --- robustness


def test_robustness_arguments_are_checked_before_any_episode(tmp_path, capsys, no_work):
    model = tmp_path / "model.zip"
    model.write_bytes(b"")
    _fails(capsys, ["robustness", "--model", str(model), str(tmp_path / "missing.zip")], "--model", "missing.zip")
    _fails(capsys, ["robustness", "--galleries", "no_such_gallery", "--out", str(tmp_path)], "--galleries")
    _fails(capsys, ["robustness", "--seeds", "0", "--out", str(tmp_path)], "--seeds")
