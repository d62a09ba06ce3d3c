"""Adversarial evaluation: the mutations do what they say, the mutants kept are certified, the
climb only makes galleries harder for its target, and the streams are the evaluation's own."""

import numpy as np
import pytest

import vl_gym
from vl_gym.lab import adversarial, mutants
from vl_gym.lab.seeds import STREAM_BASE, stream_seeds


def _gallery(name="early_neck"):
    return mutants.walls_gallery(vl_gym.GalleryEnv(gallery=f"suite:{name}").course)


def _corridor(gallery):
    env = vl_gym.GalleryEnv(gallery=gallery)
    return env.core.corridor(0.05, 3.0)


def test_a_course_round_trips_through_its_walls_gallery():
    for g in ("suite:offset_neck_up", "suite:curve_90", "paper"):
        course = vl_gym.GalleryEnv(gallery=g).course
        again = vl_gym.GalleryEnv(gallery=mutants.walls_gallery(course)).course
        assert again == course


def test_each_move_changes_the_course_as_it_says():
    straight = _gallery("long_neck")  # a straight centre line
    before = _corridor(straight)
    rng = np.random.default_rng(1)
    for kind in mutants.MUTATIONS:
        if kind in ("move_pillar", "widen_pillar"):
            continue  # they need a closed wall: see the pillar moves' test
        for _ in range(20):  # some draws find nothing to change or build an invalid course
            m, what = mutants.mutate(straight, rng, kind)
            if m is None:
                continue
            try:
                after = _corridor(m)
            except vl_gym.ConfigError:
                continue
            break
        else:
            pytest.fail(f"{kind}: no valid mutant in 20 draws")
        assert m != straight and kind in what
        n = min(len(before["s"]), len(after["s"]))
        width0, width1 = (before["hi"] - before["lo"])[:n], (after["hi"] - after["lo"])[:n]
        mid0, mid1 = (before["hi"] + before["lo"])[:n], (after["hi"] + after["lo"])[:n]
        # The corridor is read to 1.25 cm on either side.
        if kind == "narrow_neck":
            assert np.nanmin(width1 - width0) < -0.005 and np.nanmax(width1 - width0) < 0.03, what
        if kind == "widen_hall":
            assert np.nanmax(width1 - width0) > 0.05 and np.nanmin(width1 - width0) > -0.03, what
        if kind == "shift_neck":
            assert np.nanmax(np.abs(mid1 - mid0)) > 0.05 and np.nanmax(np.abs(width1 - width0)) < 0.05, what
        if kind == "lengthen":
            by = float(what.split("+")[1].split(" ")[0])
            assert m["exit_s"] == pytest.approx(straight["exit_s"] + by, abs=0.006), what  # by to the cm
        if kind == "thin_wall":  # one wall's protrusion squeezed along the line: the corridor widens beside it
            assert np.nanmax(width1 - width0) > 0.01 and np.nanmin(width1 - width0) > -0.03, what
    assert straight == _gallery("long_neck")  # the original is unchanged


def test_the_pillar_moves_insert_move_and_widen_a_closed_wall():
    straight, rng = _gallery("long_neck"), np.random.default_rng(4)
    assert mutants.mutate(straight, rng, "move_pillar")[0] is None  # no closed wall to move
    before = _corridor(straight)
    for _ in range(10):
        m, what = mutants.mutate(straight, rng, "insert_pillar")
        if m is not None:
            break
    assert "insert_pillar" in what and len(m["walls"]) == len(straight["walls"]) + 1
    assert mutants.is_closed(m["walls"][-1]) and m["walls"][-1]["solid"] == "left"
    # Standing in the corridor, it narrows the widest free run across the line where it stands.
    after = _corridor(m)
    n = min(len(before["s"]), len(after["s"]))
    assert np.nanmin((after["hi"] - after["lo"])[:n] - (before["hi"] - before["lo"])[:n]) < -0.05, what
    pillar = _gallery("pillar_centre")
    p0 = np.asarray(pillar["walls"][2]["points"])
    moved, what = mutants.mutate(pillar, rng, "move_pillar")
    p1 = np.asarray(moved["walls"][2]["points"])
    shift = [float(v) for v in what.split("(")[1].split(")")[0].split(",")]
    # A straight centre line along x: along is x, across is y; the shape is kept.
    assert (p1 - p0).mean(axis=0) == pytest.approx(shift, abs=6e-3) and np.ptp(p1 - p0, axis=0).max() < 2e-4
    widened, what = mutants.mutate(pillar, rng, "widen_pillar")
    p2 = np.asarray(widened["walls"][2]["points"])
    along, across = (float(w.split(" ")[0]) for w in what.split("x")[1:3])
    assert np.ptp(p2, axis=0) == pytest.approx(np.ptp(p0, axis=0) * [along, across], rel=1e-2), what
    assert across >= 1.1 and mutants.is_closed(widened["walls"][2])


def test_walls_that_cross_each_other_are_refused_by_the_core():
    g = _gallery("long_neck")
    assert vl_gym.check_gallery(g)["passable"]
    end = g["walls"][1]["points"][-1]
    g["walls"][0]["points"].append([end[0] - 1.0, end[1] - 1.0])  # back down through the other wall
    with pytest.raises(vl_gym.ConfigError) as e:
        vl_gym.check_gallery(g)
    assert e.value.key == "gallery.walls[1]" and "crosses gallery.walls[0]" in str(e.value)


def test_a_bend_turns_everything_beyond_it():
    g = _gallery("long_neck")
    m, what = mutants.mutate(g, np.random.default_rng(3), "bend")
    angle = np.radians(float(what.split()[1]))
    c0, c1 = np.asarray(g["centerline"]), np.asarray(m["centerline"])
    d0, d1 = c0[-1] - c0[-2], c1[-1] - c1[-2]
    turned = np.arctan2(d1[1], d1[0]) - np.arctan2(d0[1], d0[0])
    assert turned == pytest.approx(angle, abs=np.radians(0.5))  # the angle to the degree


def test_kept_mutants_are_certified_and_drawn_from_the_evaluation_streams():
    kw = {}
    kept, tried = adversarial.certified_mutants(3, kw, ["early_neck", "offset_neck_up"], seed=5, log=lambda *_: None)
    assert len(kept) == 3 and tried >= 3
    for m in kept:
        cert = vl_gym.check_gallery(m["gallery"], check=adversarial.CHECK)
        assert cert["passable"] and cert["margin_m"] >= adversarial.MIN_MARGIN_M
        assert cert["margin_m"] == m["margin_m"] and 1 <= len(m["moves"]) <= 3
    again, _ = adversarial.certified_mutants(2, kw, ["early_neck", "offset_neck_up"], seed=5, log=lambda *_: None)
    assert [m["gallery"] for m in again] == [m["gallery"] for m in kept[:2]]  # the same draws
    # The random parents' seeds are the adversarial purpose's, never a training stream's.
    seeds = stream_seeds(6, 12, "adversarial")
    assert min(seeds) >= STREAM_BASE and not set(seeds) & set(stream_seeds(6, 4096, "train"))


def test_the_climb_only_makes_galleries_harder_for_its_target():
    kept, _ = adversarial.certified_mutants(2, {}, ["early_neck"], seed=1, log=lambda *_: None)

    def fly(galleries):
        # A made-up target whose clearance falls as the gallery's total wall length grows.
        return [
            {
                "success": 1.0,
                "min_clearance_m": 1000.0 - sum(np.abs(np.diff(w["points"], axis=0)).sum() for w in g["walls"]),
            }
            for g in galleries
        ]

    start = sorted(r["min_clearance_m"] for r in fly([m["gallery"] for m in kept]))
    climbed = adversarial.climb(fly, kept, {}, seed=1, size=2, generations=2, log=lambda *_: None)
    # Slot by slot (the least clear first): a child replaces its parent only when it scores less.
    assert len(climbed) == 2 and all(m["score"] <= s for m, s in zip(climbed, start))
    for m in climbed:
        assert m["score"] == pytest.approx(fly([m["gallery"]])[0]["min_clearance_m"])
        assert adversarial.certified(vl_gym.check_gallery(m["gallery"], check=adversarial.CHECK))
