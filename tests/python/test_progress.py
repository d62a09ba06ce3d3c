"""Progress and logs: bars on stderr only when asked or on a terminal, ``--no-progress`` on every
long command, and the study's results as one row per metric."""

import io
import sys

import pytest

from vl_gym import ConfigError, cli
from vl_gym.lab import progress
from vl_gym.lab.sweep import results_markdown

LONG = ("train", "evaluate", "robustness", "sweep", "reproduce", "check")


@pytest.mark.parametrize("command", LONG)
def test_every_long_command_takes_no_progress(command, capsys):
    with pytest.raises(SystemExit):
        cli.main([command, "--help"])
    assert "--no-progress" in capsys.readouterr().out


def test_bars_only_when_asked_or_on_a_terminal(monkeypatch):
    class Tty(io.StringIO):
        def isatty(self):
            return True

    monkeypatch.setattr(sys, "stderr", io.StringIO())
    assert not progress.enabled(None) and progress.enabled(True) and not progress.enabled(False)
    with progress.bar(3, "quiet") as b:
        b.update(3)
    assert sys.stderr.getvalue() == "", "no terminal, not asked: no bar"
    with progress.bar(3, "asked", True) as b:
        b.update(3)
    assert "asked" in sys.stderr.getvalue() and "3/3" in sys.stderr.getvalue()
    monkeypatch.setattr(sys, "stderr", Tty())
    assert progress.enabled(None) and not progress.enabled(False)
    with pytest.raises(TypeError, match="progress must be True, False or None, got 'yes'"):
        progress.enabled("yes")


def test_reproduce_draws_its_bar_on_stderr_and_prints_the_same_lines(tmp_path, capsys):
    from vl_gym.cli.reproduce import reproduce

    reproduce(tmp_path / "a", progress=True)
    with_bar = capsys.readouterr()
    reproduce(tmp_path / "b", progress=False)
    without = capsys.readouterr()
    assert "reproduce" in with_bar.err and "6/6" in with_bar.err and without.err == ""
    strip = lambda out: [line.split(" steps in ")[0] for line in out.splitlines()]  # noqa: E731 - timings differ
    assert strip(with_bar.out.replace("/a/", "/")) == strip(without.out.replace("/b/", "/"))
    assert (tmp_path / "a" / "summary.md").read_text() == (tmp_path / "b" / "summary.md").read_text()


def test_results_md_has_a_row_per_metric_and_a_column_per_seed():
    rows = [
        {"seed": 2, "suite/success": 0.7, "random/success": 0.9, "wall_s": 1500.0},
        {"seed": 0, "suite/success": 0.9, "random/success": 1.0, "wall_s": 1400.0},
        {"seed": 1, "suite/success": 0.8, "random/success": 0.95, "wall_s": 1450.0},
    ]
    keys = ["random/success", "seed", "suite/success", "wall_s"]
    md = results_markdown("study", rows, ["seed"], keys).splitlines()
    table = [line for line in md if line.startswith("|")]
    assert table[0] == "| metric | seed=0 | seed=1 | seed=2 | mean | 95 % interval |"
    assert all(line.count("|") == 7 for line in table), "every row as wide as the header"
    body = {line.split(" | ")[0][2:]: line.split(" | ")[1:] for line in table[2:]}
    assert list(body) == ["random/success", "suite/success", "wall_s"], "a row per metric, the grid key none"
    suite = body["suite/success"]
    assert suite[:4] == ["0.900", "0.800", "0.700", "0.800"], "the trials in seed order, then the mean"
    # Student's t of 2 degrees of freedom: 0.8 ± 4.303 · 0.1 / √3.
    assert suite[4] == "[0.552, 1.048] |"
    assert body["wall_s"][:4] == ["1,400", "1,450", "1,500", "1,450"]


def test_results_md_of_one_trial_has_no_interval():
    md = results_markdown("one", [{"seed": 0, "suite/success": 0.5}], ["seed"], ["seed", "suite/success"])
    assert "| suite/success | 0.500 | 0.500 |  |" in md


def test_sweep_resume_without_a_study_names_resume(tmp_path, capsys):
    cfg = tmp_path / "s.toml"
    cfg.write_text('name = "gone"\nbase = "configs/train/dagger_gallery.toml"\n[grid]\nseed = [0]\n')
    assert cli.main(["sweep", "--config", str(cfg), "--runs-dir", str(tmp_path), "--resume"]) == 2
    assert "--resume: no study to resume" in capsys.readouterr().err
    with pytest.raises(ConfigError, match="--resume"):
        from vl_gym.lab.sweep import sweep

        sweep(cfg, runs_dir=str(tmp_path), resume=True)
