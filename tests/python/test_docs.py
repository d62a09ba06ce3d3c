"""The docs site's generated pages cover what they claim to, and the hand-written pages' commands
and snippets run as written."""

from __future__ import annotations

import importlib.util
import json
import logging
import os
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import vl_gym

ROOT = Path(__file__).resolve().parents[2]
DOCS = ROOT / "docs"


def load_generator():
    spec = importlib.util.spec_from_file_location("gen_pages", DOCS / "gen_pages.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


GEN = load_generator()


def table_cells(page: str, column: int) -> list[str]:
    """The cells of ``column`` of every table row of ``page`` (header and rule rows left out)."""
    out = []
    for line in page.splitlines():
        if line.startswith("| ") and not line.startswith("| index") and not line.startswith("| key"):
            cells = [c.strip() for c in line.strip("|").split(" | ")]
            if len(cells) > column:
                out.append(cells[column])
    return out


@pytest.mark.parametrize("env_id", ["vl_gym/Gallery-v0", "vl_gym/Gallery3Link-v0"])
def test_interface_pages_list_every_spec_entry(env_id):
    assert env_id in GEN.env_ids()
    page = GEN.spec_page(env_id)
    spec = vl_gym.env_spec(GEN.env_config_of(env_id))
    labels = table_cells(page, 1)
    expected = [f"`{v['label']}`" for v in spec["observation"]] + [f"`{v['label']}`" for v in spec["action"]]
    assert [c for c in labels if c in expected] == expected
    keys = table_cells(page, 0)
    assert [f"`{name}`" for name, *_ in spec["info"]] == [k for k in keys if k.strip("`") in vl_gym.INFO_KEYS]
    assert f"`Box({len(spec['observation'])},)`" in page and f"`Box({len(spec['action'])},)`" in page


def test_interface_page_rows_carry_units_and_bounds():
    page = GEN.spec_page("vl_gym/Gallery-v0")
    assert "| 0 | `to_exit` | m | −1 | 3 |" in page
    assert "| 2 | `heading_rate` | rad/s | −π/4 (−45°/s) | π/4 (45°/s) |" in page
    assert "| `min_clearance` | float64 | m |" in page


def test_config_page_lists_every_key_with_its_core_default(caplog):
    with caplog.at_level(logging.WARNING):
        rows, _ = GEN.config_rows()
    assert not caplog.records, [r.getMessage() for r in caplog.records]
    keys = [r["key"] for r in rows]
    assert len(keys) == len(set(keys))
    core = GEN.flatten(vl_gym.build_env_config())
    file_keys = [k for k, *_ in GEN.toml_keys(GEN.DEFAULT_TOML.read_text())[0]]
    assert set(core) | set(file_keys) == set(keys)
    by_key = {r["key"]: r for r in rows}
    assert by_key["dt"]["default"] == "`0.01`" and by_key["dt"]["unit"] == "s"
    assert by_key["limits.max_joint_rate_deg"]["unit"] == "deg/s"
    assert by_key["disturbances.speed_limit_mps"]["default"].startswith("unset")
    assert all(r["doc"] for r in rows), [r["key"] for r in rows if not r["doc"]]
    page = GEN.config_page()
    for key in keys:
        assert f"| `{key.rsplit('.', 1)[-1]}` |" in page


def test_every_command_has_a_page_with_its_help():
    from vl_gym import cli

    pages = GEN.cli_pages()
    for module in cli.COMMANDS:
        name = module.__name__.rsplit(".", 1)[-1]
        assert f"usage: vl-gym {name}" in pages[f"cli/{name}.md"]
    assert "usage: vl-gym" in pages["cli/index.md"]


def test_every_public_module_has_an_api_page():
    pages = GEN.api_pages()
    for module in GEN.API_MODULES:
        assert f"::: {module}" in pages[f"api/{module}.md"]


def blocks(page: Path, lang: str) -> list[str]:
    return re.findall(rf"```{lang}\n(.*?)```", page.read_text(), re.S)


def test_own_gallery_page_runs_as_written(tmp_path):
    """Every shell line and Python block of docs/own-gallery.md, in a folder holding only the
    page's gallery file."""
    page = DOCS / "own-gallery.md"
    shutil.copy(DOCS / "examples" / "my_gallery.toml", tmp_path / "my_gallery.toml")
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}"}
    shell = [line for b in blocks(page, "bash") for line in b.splitlines() if line.strip()]
    python = blocks(page, "python")
    assert shell and len(python) >= 4
    for line in shell:
        r = subprocess.run(shlex.split(line), cwd=tmp_path, env=env, capture_output=True, text=True)
        assert r.returncode == 0, (line, r.stdout, r.stderr)
        assert r.stdout.startswith("passable"), (line, r.stdout)
    assert json.loads((tmp_path / "certificate.json").read_text())["passable"]
    for code in python:
        r = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=env, capture_output=True, text=True)
        assert r.returncode == 0, (code, r.stderr)


def test_index_page_snippet_runs(tmp_path):
    (code,) = blocks(DOCS / "index.md", "python")
    r = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith("success:")
