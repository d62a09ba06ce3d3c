"""The passability certificate from Python: check_gallery and vl-gym check."""

from __future__ import annotations

import json

import pytest

from vl_gym import ConfigError, check_gallery
from vl_gym.cli import main


def walls(half_width: float) -> dict:
    """A hall 1.2 m wide with a straight neck of ``half_width`` from x = 2 to 3.5."""
    up = [[-1.0, 0.6], [1.7, 0.6], [2.0, half_width], [3.5, half_width], [3.8, 0.6], [6.0, 0.6]]
    return {
        "kind": "walls",
        "walls": [{"points": up, "solid": "left"}, {"points": [[x, -y] for x, y in up], "solid": "right"}],
        "centerline": [[-0.5, 0.0], [5.5, 0.0]],
        "start_s": 0.5,
        "exit_s": 4.2,
    }


SMALL = {"max_lateral_m": 0.3, "max_heading_deg": 20.0}


def test_the_paper_gallery_is_passable_and_a_too_narrow_neck_is_not():
    paper = check_gallery("paper", check=SMALL)
    assert paper["passable"] and paper["margin_m"] > 0.0 and paper["path"]
    assert set(paper["bottleneck"]) == {"s", "lateral_m", "heading_offset", "theta"}
    # The default formation (9 agents, arms of 0.4 m, theta_min 60 deg, radius 3 cm) spans at
    # least 0.4 sin 60 deg = 0.346 m across, turned: a neck 0.3 m wide stops it.
    shut = check_gallery(walls(0.15), check=SMALL)
    # Blocked, its margin is an upper bound under half the check step (0.5 mm).
    assert not shut["passable"] and shut["path"] == [] and shut["margin_m"] < 5e-4
    assert 2.0 < shut["bottleneck"]["s"] < 3.2
    # Folding further lets it through the same neck.
    assert check_gallery(walls(0.2), check=SMALL, limits={"theta_min_deg": 30.0})["passable"]


def test_bad_input_names_its_key():
    with pytest.raises(ConfigError) as e:
        check_gallery("paper", check={"step_s_m": -1})
    assert e.value.key == "check.step_s_m"
    with pytest.raises(ConfigError) as e:
        check_gallery("paper", check={"nope": 1})
    assert e.value.key.startswith("check")
    with pytest.raises(ConfigError) as e:
        check_gallery("paper", seed=-1)
    assert e.value.key == "seed"


def test_the_cli_reports_and_exits_by_the_verdict(tmp_path, capsys):
    good, bad = tmp_path / "good.json", tmp_path / "bad.json"
    good.write_text(json.dumps(walls(0.3)))
    bad.write_text(json.dumps({"gallery": walls(0.15)}))
    out = tmp_path / "cert" / "c.json"
    assert main(["check", str(good), "--json", str(out)]) == 0
    assert "passable: margin" in capsys.readouterr().out and json.loads(out.read_text())["passable"]
    assert main(["check", str(bad)]) == 1
    assert "NOT passable" in capsys.readouterr().out
