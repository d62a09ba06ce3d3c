"""The Python API over the simulator: shapes, the paper's claims, and errors as ValueError."""

import copy
import math

import numpy as np
import pytest

import vl_gym
from vl_gym import cli
from vl_gym.cli.reproduce import reproduce

PAPER = ["circle_9", "gallery_2link", "circle_5", "gallery_3link", "gallery_virtual_structure"]


@pytest.fixture(scope="module")
def gallery2():
    return vl_gym.run_scenario("gallery_2link")


def test_builtins_are_the_shipped_configs():
    from pathlib import Path

    root = Path(__file__).resolve().parents[2] / "configs" / "scenarios"
    builtins = vl_gym.builtin_scenarios()
    # In the paper's order, which `vl-gym reproduce` follows, then its gallery flown by the learned planner.
    assert list(builtins) == [*PAPER, "gallery_learned"]
    for name, text in builtins.items():
        assert (root / f"{name}.toml").read_text() == text


def test_trajectory_shapes(gallery2):
    tr = gallery2
    T = len(tr.t)
    assert T == 2001 and tr.t[-1] == pytest.approx(20.0)
    assert tr.positions.shape == (T, 9, 2) and tr.placeholders.shape == (T, 9, 2)
    assert tr.pose_desired.shape == (T, 3) and tr.pose_fitted.shape == (T, 3)
    assert tr.theta_desired.shape == (T, 1) and tr.theta_real.shape == (T, 1)
    assert tr.link_frames.shape == (T, 2, 3)
    assert tr.clearance.shape == (T, 9) and tr.collisions.shape == (T,)
    assert tr.links == [[0, 1, 2, 3, 4], [4, 5, 6, 7, 8]]
    assert len(tr.walls) == 2


def test_gallery_2link_claims(gallery2):
    tr = gallery2
    late = tr.t >= 2.0
    assert tr.tracking_max[late].max() <= 1e-3
    assert tr.collisions.sum() == 0
    assert tr.min_clearance.min() > 0
    assert np.degrees(np.abs(tr.theta_real - tr.theta_desired)[late]).max() <= 0.5
    # Eq. 14 at the start: a vertical line (psi = 90 deg).
    assert math.degrees(tr.pose_desired[0, 2]) == pytest.approx(90.0)
    assert np.ptp(tr.positions[0, :, 0]) < 1e-12


@pytest.mark.parametrize("name", ["circle_9", "circle_5"])
def test_circles_form_within_3s(name):
    tr = vl_gym.run_scenario(name)
    assert tr.tracking_max[0] > 0.1
    assert tr.tracking_max[tr.t >= 3.0].max() <= 1e-3
    assert tr.metrics["formation_time_s"] <= 3.0


def test_three_links_straight_reproduce_two_links(gallery2):
    cfg = vl_gym.load_scenario("gallery_3link")
    cfg["schedule"]["theta_keyframes"][1] = [[0.0, 180.0]]
    three = vl_gym.run_scenario(cfg)
    assert np.abs(three.positions - gallery2.positions).max() <= 1e-9


def test_line_collides():
    cfg = vl_gym.load_scenario("gallery_2link")
    cfg["schedule"]["theta_keyframes"] = [[[0.0, 180.0]]]
    tr = vl_gym.run_scenario(cfg)
    assert tr.wall_collisions.sum() > 0 and tr.min_clearance.min() < 0


def test_communication(gallery2):
    c = gallery2.metrics["communication"]
    assert c["ratio"] == pytest.approx(2 / 27)
    assert vl_gym.run_scenario("circle_9").metrics["max_server_load"] == 5
    assert vl_gym.run_scenario("circle_5").metrics["max_server_load"] == 3
    assert vl_gym.run_scenario("gallery_virtual_structure").metrics["max_server_load"] == 9


def _bad(mutate):
    cfg = copy.deepcopy(vl_gym.load_scenario("gallery_2link"))
    mutate(cfg)
    return cfg


BAD = {
    "unknown key": (lambda c: c.update(speed=1), "speed", "unknown field"),
    "link of one agent": (
        lambda c: c["linkage"]["links"][1].update(agents=[4]),
        "linkage.links[1].agents",
        "at least 2 agents",
    ),
    "links not sharing the joint": (
        lambda c: c["linkage"]["links"][1].update(agents=[5, 6, 7, 8, 4]),
        "linkage.links[1].agents",
        "joint agent",
    ),
    "dt zero": (lambda c: c.update(dt=0.0), "dt", "> 0"),
    "dt negative": (lambda c: c.update(dt=-0.01), "dt", "> 0"),
    "index out of range": (
        lambda c: c["linkage"]["links"][1].update(agents=[4, 5, 6, 7, 9]),
        "linkage.links[1].agents",
        "out of range",
    ),
    "negative index": (lambda c: c["linkage"]["links"][0].update(agents=[-1, 1]), "linkage.links[0].agents", ""),
    "nan spacing": (lambda c: c["linkage"]["links"][0].update(spacing_m=float("nan")), "", ""),
    "wrong type": (lambda c: c.update(duration_s="long"), "duration_s", "invalid type"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_configs_raise_value_error(case):
    mutate, key, reason = BAD[case]
    cfg = _bad(mutate)
    with pytest.raises(ValueError) as err:
        vl_gym.run_scenario(cfg)
    msg = str(err.value)
    assert msg.startswith(key), msg
    assert reason in msg
    with pytest.raises(ValueError):
        vl_gym.load_scenario(cfg)


def test_bad_paths_and_names():
    with pytest.raises(ValueError, match="does not exist"):
        vl_gym.run_scenario("no/such/file.toml")
    with pytest.raises(ValueError, match="built-in scenario"):
        vl_gym.run_scenario("circle_7")
    with pytest.raises(TypeError):
        vl_gym.run_scenario(3)


def test_toml_file(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text(vl_gym.builtin_scenarios()["circle_5"].replace("duration_s = 10.0", "duration_s = 1.0"))
    tr = vl_gym.run_scenario(p)
    assert len(tr.t) == 101


def test_cli_simulate_and_error(tmp_path, capsys):
    png = tmp_path / "g.png"
    assert cli.main(["simulate", "circle_5", "--plot", str(png)]) == 0
    assert png.stat().st_size > 10_000
    assert '"formation_time_s"' in capsys.readouterr().out
    assert cli.main(["simulate", "nope"]) == 2
    assert "built-in scenario" in capsys.readouterr().err


def test_cli_reproduce(tmp_path):
    summary = reproduce(tmp_path)
    text = summary.read_text()
    for name in PAPER:
        assert f"## {name}" in text
        for kind in ("trajectory", "tracking", "angles"):
            assert (tmp_path / f"{name}_{kind}.png").stat().st_size > 10_000
    assert (tmp_path / "communication.png").exists()
    assert [text.index(f"## {name}") for name in PAPER] == sorted(text.index(f"## {name}") for name in PAPER)
    assert "0.0741" in text
    # The learned planner beside Eqs. 13-15: one figure, one table with a row each.
    assert (tmp_path / "gallery_learned_vs_eqs.png").stat().st_size > 50_000
    table = text[text.index("## The paper's gallery: the learned planner") :]
    rows = [line for line in table.splitlines() if line.startswith("| Eqs. 13-15") or line.startswith("| learned")]
    assert len(rows) == 2 and all(line.count("|") == 10 for line in rows), rows
