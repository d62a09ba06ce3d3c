"""tools/check_private_names.py, the lint that refuses another module's private names (``make
lint``): it passes on the repository and fails on each kind of use it refuses."""

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
CHECK = ROOT / "tools" / "check_private_names.py"


def _check(*paths: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(CHECK), *map(str, paths)], capture_output=True, text=True, cwd=ROOT)


def test_the_repository_passes():
    out = _check()
    assert out.returncode == 0, out.stdout


@pytest.mark.parametrize(
    "source, what",
    [
        ("from vl_gym.envs import _seed_list\n", "private name: from vl_gym.envs import _seed_list"),
        ("from .envs import _Batch, check_action\n", "private name: from .envs import _Batch"),
        ("from vl_gym import _core\n", "private name: from vl_gym import _core"),  # the env package's alone
        ("import vl_gym._core\n", "private module: import vl_gym._core"),
        ("from vl_gym._core import VecEnv\n", "private module: from vl_gym._core import"),
        ("from vl_gym.cli._paths import output_dir\n", "private module: from vl_gym.cli._paths import"),
        ("def f(env):\n    return env._core.state(0)\n", "private attribute: env._core"),
        ("import vl_gym.envs as E\n\nE._check_action = print\n", "private attribute: E._check_action"),
    ],
)
def test_a_use_of_a_private_name_fails(tmp_path, source, what):
    scratch = tmp_path / "scratch.py"
    scratch.write_text(source)
    out = _check(scratch)
    assert out.returncode == 1, out.stdout
    assert f"{scratch}:" in out.stdout and what in out.stdout, out.stdout


def test_public_names_dunders_and_ones_own_private_names_pass(tmp_path):
    scratch = tmp_path / "scratch.py"
    scratch.write_text(
        "from __future__ import annotations\n\n"
        "from vl_gym import GalleryEnv, __version__\n\n\n"
        "class Env(GalleryEnv):\n"
        "    _count = 0\n\n"
        "    def step(self, action):\n"
        "        self._last = action\n"
        "        type(self).__name__\n"
        "        return super().step(action)\n\n"
        "    @classmethod\n"
        "    def made(cls):\n"
        "        return cls._count\n\n\n"
        "def _helper():\n"
        "    return _helper.__doc__\n"
    )
    out = _check(scratch)
    assert out.returncode == 0, out.stdout
