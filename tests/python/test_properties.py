"""Property tests (hypothesis) of the gallery environments under arbitrary inputs.

Configs, explicit walls, actions, seeds, reset masks and batch sizes are drawn at random. The
properties: every input is either refused with the documented error (``ConfigError`` naming a
key that was changed, ``ValueError``/``TypeError`` for an action, ``ResetNeeded``) or simulated
with finite outputs; a refused input changes nothing (state and RNG); a reset with a seed does
not depend on the history; a ``GalleryVectorEnv`` row is a single ``GalleryEnv``.

The runs are deterministic (``derandomize=True``, no example database) and take well under a
minute. For a long hunt, ``VL_GYM_FUZZ_EXAMPLES=N`` scales every property's example count so
that a property of 100 examples by default runs N (the others in proportion), e.g.
``VL_GYM_FUZZ_EXAMPLES=20000 pytest -q tests/python/test_properties.py``; with
``VL_GYM_FUZZ_RANDOM=1`` every run draws other examples (``--hypothesis-seed=N`` repeats one).
A failure prints a ``@reproduce_failure`` blob.
"""

from __future__ import annotations

import contextlib
import copy
import math
import os

import gymnasium.error
import numpy as np
import pytest
from gymnasium.error import ResetNeeded
from gymnasium.vector import AutoresetMode
from hypothesis import HealthCheck, assume, event, given, note, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import vl_gym
from vl_gym.baselines import CentreLinePlanner, GeometricPlanner, OraclePlanner, PaperSchedule

# ---------------------------------------------------------------------------------------------
# Settings


def _examples(default: int) -> int:
    """``default`` examples, scaled by ``VL_GYM_FUZZ_EXAMPLES`` (given for a base of 100)."""
    n = os.environ.get("VL_GYM_FUZZ_EXAMPLES")
    return default if not n else max(1, default * int(n) // 100)


def _settings(default_examples: int):
    return settings(
        max_examples=_examples(default_examples),
        deadline=None,
        database=None,
        derandomize=not os.environ.get("VL_GYM_FUZZ_RANDOM"),
        print_blob=True,
        suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much, HealthCheck.data_too_large],
    )


# Huge config values make the observation bounds overflow float32 when the spaces are built; the
# properties check the simulated values, not these warnings.
pytestmark = pytest.mark.filterwarnings("ignore::RuntimeWarning")

# ---------------------------------------------------------------------------------------------
# Helpers

DEFAULT = vl_gym.build_env_config()
BASES = {
    "default": DEFAULT,
    "3link": vl_gym.build_env_config(linkage="3link"),
    "paper": vl_gym.build_env_config(gallery="paper"),
}
SEEDS = st.one_of(st.integers(0, 2**16), st.integers(0, 2**64 - 1))
INFO_NAMES = [*vl_gym.INFO_KEYS, "is_success"]  # a single env's info keys: the spec's, and success under SB3's name


@contextlib.contextmanager
def _no_panics(what: str):
    """Turns a ``BaseException`` that is not an ``Exception`` (pyo3's ``PanicException``) into a
    test failure that hypothesis can shrink."""
    try:
        yield
    except (KeyboardInterrupt, SystemExit, GeneratorExit):
        raise
    except Exception:
        raise
    except BaseException as e:
        raise AssertionError(f"{what} raised {type(e).__name__} (not an Exception): {e}") from e


def _bad_info(info: dict) -> list[str]:
    return [k for k, v in info.items() if not np.isfinite(float(v))]


def _assert_finite(where: str, env, obs, info, reward: float = 0.0) -> None:
    bad_obs = [n for n, x in zip(env.observation_names, obs) if not np.isfinite(x)]
    assert not bad_obs, f"{where}: non-finite observation entries {bad_obs}"
    space = env.observation_space
    outside = [n for n, x, lo, hi in zip(env.observation_names, obs, space.low, space.high) if not lo <= x <= hi]
    assert not outside, f"{where}: observation entries outside the observation space {outside}"
    assert np.isfinite(reward), f"{where}: reward {reward} (info {info})"
    assert not _bad_info(info), f"{where}: non-finite info {_bad_info(info)} (info {info})"


def _actions(shape: tuple[int, ...], n: int, seed: int, style: str) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    if style == "max":
        return [np.ones(shape, np.float32)] * n
    if style == "min":
        return [-np.ones(shape, np.float32)] * n
    if style == "forward":  # full speed ahead: walls come soon
        acts = rng.uniform(-1, 1, (n, *shape)).astype(np.float32)
        acts[..., 0] = 1.0
        return list(acts)
    return list(rng.uniform(-1, 1, (n, *shape)).astype(np.float32))


ACTION_STYLES = st.sampled_from(["random", "forward", "max", "min"])


def _run_finite(env, seed: int, n_steps: int, act_seed: int, style: str, where: str) -> None:
    """Reset and up to ``n_steps`` steps, every output finite."""
    with _no_panics(f"{where}: reset"):
        obs, info = env.reset(seed=seed)
    _assert_finite(f"{where}: reset", env, obs, info)
    for t, a in enumerate(_actions(env.action_space.shape, n_steps, act_seed, style)):
        with _no_panics(f"{where}: step {t}"):
            obs, r, te, tr, info = env.step(a)
        _assert_finite(f"{where}: step {t} (action {a.tolist()})", env, obs, info, r)
        if te or tr:
            break


def _key(path: tuple) -> str:
    """A path as the core names keys: ``linkage.links[1].spacing_m``."""
    s = ""
    for k in path:
        s += f"[{k}]" if isinstance(k, int) else (f".{k}" if s else str(k))
    return s


def _related(a: str, b: str) -> bool:
    """``a`` and ``b`` are the same key, or one contains the other."""
    return (
        a == b or bool(a and b.startswith(a) and b[len(a)] in ".[") or bool(b and a.startswith(b) and a[len(b)] in ".[")
    )


# Documented constraints between two keys: a change to one may be reported on the other.
COUPLED = [
    ("dt", "controller.kp"),  # kp * dt <= 1
    ("limits.max_speed_mps", "limits.min_speed_mps"),  # min <= max
    ("agents.radius_m", "reward.clearance_margin_m"),  # margin <= 0.2 - radius
    ("gallery.difficulty", "gallery.difficulty_max"),  # difficulty <= difficulty_max
    ("linkage", "agents.radius_m"),  # neighbours start at least two radii apart
    ("linkage", "linkage"),  # agent indices, counts and links are checked together
    ("linkage", "gallery"),  # the formation must fit the gallery at the start
    ("agents.radius_m", "gallery"),
]


def _blamed_key_ok(key: str, changed: list[tuple]) -> bool:
    keys = [_key(p) for p in changed]
    if any(_related(key, k) for k in keys):
        return True
    return any(
        (_related(a, k) and _related(key, b)) or (_related(b, k) and _related(key, a)) for a, b in COUPLED for k in keys
    )


# ---------------------------------------------------------------------------------------------
# 1. Configs


def _tree_paths(node, prefix: tuple = ()):
    if isinstance(node, dict):
        for k, v in node.items():
            yield (*prefix, k)
            yield from _tree_paths(v, (*prefix, k))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield (*prefix, i)
            yield from _tree_paths(v, (*prefix, i))


PATHS = sorted({p for b in BASES.values() for p in _tree_paths(b)}, key=_key)
_MISSING = object()


def _get(cfg, path):
    node = cfg
    for k in path:
        if isinstance(node, dict) and k in node:
            node = node[k]
        elif isinstance(node, list) and isinstance(k, int) and k < len(node):
            node = node[k]
        else:
            return _MISSING
    return node


def _set(cfg, path, value) -> bool:
    node = _get(cfg, path[:-1])
    last = path[-1]
    if isinstance(node, dict) and not isinstance(last, int):
        node[last] = value
        return True
    if isinstance(node, list) and isinstance(last, int) and last < len(node):
        node[last] = value
        return True
    return False


DICT_PATHS = [()] + [p for p in PATHS if isinstance(_get(DEFAULT, p), dict)]
FLOAT_EDGES = [0.0, -0.0, 1.0, -1.0, 0.5, 1e-300, -1e-300, 5e-324, 1e-9, 1e6, 1e9, 1e38, 3.5e38, 1e50, 1e100]
FLOAT_EDGES += [1e154, 1e155, 1e200, 1e300, -1e300, 1.7976931348623157e308, math.nan, math.inf, -math.inf]
INT_EDGES = [0, 1, -1, 2, 3, 20, 21, 1000, 1001, 2**31, 2**32, 2**53 + 1, 2**63, 2**64 - 1, 2**64, -(2**63), 10**400]
NUMBERS = st.one_of(
    st.sampled_from(FLOAT_EDGES),
    st.sampled_from(INT_EDGES),
    st.floats(),
    st.floats(-10, 10),
    st.integers(-5, 100),
    st.integers(),
)
WRONG_TYPES = st.one_of(
    st.none(), st.booleans(), st.text(max_size=3), st.just({}), st.just({"x": 1}), st.just("random")
)
VALUES = st.one_of(
    NUMBERS,
    NUMBERS,
    WRONG_TYPES,
    st.lists(NUMBERS, max_size=3),
    st.lists(st.floats(-5, 20), min_size=2, max_size=2),
)


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


# Mostly the numeric keys (the bounds under test), sometimes any key, now and then an unknown one.
NUMERIC_PATHS = [p for p in PATHS if any(_is_number(_get(b, p)) for b in BASES.values())]
KEYS = st.sampled_from(NUMERIC_PATHS * 8 + PATHS + [(*p, "no_such_key") for p in DICT_PATHS if not p or len(p) == 1])
SCALES = [0.0, 0.1, 0.5, 0.9, 1.1, 2.0, 10.0, 1e3, 1e6, 1e12, 1e40, 1e100, 1e155, 1e160, 1e300]


def _near(default):
    """Values a key might plausibly get: its default scaled, up to absurdly large (so that
    accepted configs are common and accepted extremes are explored)."""
    if isinstance(default, bool) or not isinstance(default, (int, float)):
        return st.nothing()
    d = default if default != 0 else 1.0
    scaled = st.sampled_from(SCALES).map(lambda k: d * k)
    if isinstance(default, int):
        return st.one_of(st.integers(0, 3 * d + 3), scaled.map(lambda x: int(min(x, 2**64))))
    return st.one_of(scaled, st.floats(0, 3 * abs(d)), st.floats(*sorted([0.5 * d, 2 * d])))


@st.composite
def perturbation(draw):
    path = draw(KEYS)
    defaults = [_get(b, path) for b in BASES.values()]
    nums = [d for d in defaults if _is_number(d)]
    if nums and draw(st.integers(0, 3)) > 0:
        return path, draw(_near(nums[0]))
    if path[-1] == "stations_m" and draw(st.booleans()):  # any count of increasing stations
        k = draw(st.integers(0, 100))
        return path, [round(-1 + 3 * i / max(k, 1), 6) for i in range(k)]
    unset_by_default = ("noise_std_mps", "speed_limit_mps", "accel_limit_mps2", "dropout_s", "difficulty_max")
    if path[-1] in unset_by_default:
        return path, draw(st.one_of(st.lists(st.floats(0, 2), min_size=2, max_size=2), st.floats(0, 2), VALUES))
    return path, draw(VALUES)


TABLES = [p for p in DICT_PATHS if p and any(_is_number(v) for v in _get(DEFAULT, p).values())]


@st.composite
def table_perturbation(draw):
    """Every number of one table set to one value (sums of weights overflow, say)."""
    table = draw(st.sampled_from(TABLES))
    value = draw(st.one_of(st.sampled_from([1.7976931348623157e308, 1e308, 1e300, 1e154, 0.0, -1.0]), NUMBERS))
    return [((*table, k), value) for k, v in _get(DEFAULT, table).items() if _is_number(v)]


def _dedup(groups) -> list:
    seen, out = set(), []
    for path, value in (kv for g in groups for kv in g):
        if path not in seen:
            seen.add(path)
            out.append((path, value))
    return out


PERTURBATIONS = st.lists(
    st.one_of(perturbation().map(lambda kv: [kv]), perturbation().map(lambda kv: [kv]), table_perturbation()),
    min_size=1,
    max_size=3,
).map(_dedup)


def _perturbed(base: str, perturbations) -> tuple[dict, list[tuple], dict]:
    cfg = copy.deepcopy(BASES[base])
    changed, values = [], {}
    for path, value in perturbations:
        if _set(cfg, path, copy.deepcopy(value)):
            changed.append(path)
            values[_key(path)] = value
    return cfg, changed, values


@_settings(500)
@given(
    base=st.sampled_from(sorted(BASES)),
    perturbations=PERTURBATIONS,
    seed=SEEDS,
    n_steps=st.integers(1, 4),
    act_seed=st.integers(0, 2**16),
    style=ACTION_STYLES,
)
def test_config_is_refused_naming_a_changed_key_or_simulates_finitely(
    base, perturbations, seed, n_steps, act_seed, style
):
    cfg, changed, values = _perturbed(base, perturbations)
    assume(changed)
    note(f"changed: {values}")
    try:
        with _no_panics("GalleryEnv(config)"):
            env = vl_gym.GalleryEnv(config=cfg)
    except vl_gym.ConfigError as e:
        assert isinstance(e, ValueError)
        assert _blamed_key_ok(e.key, changed), f"ConfigError blames {e.key!r}, but {sorted(values)} changed: {e}"
        # The vector env refuses it too, naming the same key.
        with pytest.raises(vl_gym.ConfigError) as ve:
            vl_gym.GalleryVectorEnv(2, num_threads=1, config=cfg)
        assert ve.value.key == e.key
        event(f"config refused: {e.key}")
        return
    event("config accepted")
    _run_finite(env, seed, n_steps, act_seed, style, "accepted config")
    with _no_panics("GalleryVectorEnv(config)"):
        vl_gym.GalleryVectorEnv(2, num_threads=1, config=cfg)


# ---------------------------------------------------------------------------------------------
# 2. Explicit walls

# Coordinates beyond ±1e4 m are refused (tests/config_errors.rs); the walls drawn stay within.
MAX_COORD = 1e4
COORDS = st.one_of(
    st.floats(-10, 10),
    st.sampled_from([0.0, 0.5, -0.5, 1e-9, 1e-7, MAX_COORD, -MAX_COORD]),
    st.floats(-MAX_COORD, MAX_COORD),
)
POINTS = st.tuples(COORDS, COORDS).map(list)
SIDES = st.sampled_from(["left", "right"])


@st.composite
def raw_gallery(draw):
    """Walls and centre line as arbitrary polylines (mostly wrong, sometimes malformed)."""
    g = {
        "kind": "walls",
        "walls": draw(
            st.lists(
                st.fixed_dictionaries(
                    {"points": st.lists(POINTS, max_size=5), "solid": st.one_of(SIDES, st.just("up"))}
                ),
                max_size=4,
            )
        ),
        "centerline": draw(st.lists(POINTS, max_size=5)),
    }
    if draw(st.booleans()):
        g["start_s"] = draw(st.one_of(st.floats(-1, 20), st.sampled_from([0.0, 0.5, 1e4, -0.0])))
    if draw(st.booleans()):
        g["exit_s"] = draw(st.one_of(st.floats(-1, 20), st.sampled_from([0.0, 1e4]), st.none()))
    if draw(st.integers(0, 9)) == 0:  # malformed pieces
        bad = draw(
            st.sampled_from(
                [
                    ("walls", [{"points": [[0, 1, 2], [3, 4, 5]], "solid": "left"}]),
                    ("walls", [{"points": [[0, 1], [2, 3]]}]),
                    ("walls", [{"points": [[0, 1], [2, 3]], "solid": "left", "extra": 1}]),
                    ("walls", {"points": []}),
                    ("centerline", [[0, "a"], [1, 1]]),
                    ("centerline", None),
                    ("start_s", "0.5"),
                    ("bogus", 1),
                ]
            )
        )
        g[bad[0]] = bad[1]
    return g, "raw"


@st.composite
def corridor_gallery(draw):
    """A corridor: a centre line of a few segments and walls offset from it to each side, with
    random widths, scale, start/exit and random mistakes (a wall missing, reversed, its solid
    side flipped, a vertex moved)."""
    x, y = draw(st.floats(-50, 50)), draw(st.floats(-50, 50))
    h = draw(st.floats(-math.pi, math.pi))
    scale = draw(st.sampled_from([1.0] * 8 + [0.1, 10.0, 100.0]))
    pts = [(x, y)]
    for _ in range(draw(st.integers(1, 4))):
        h += math.radians(draw(st.floats(-100, 100)))
        seg = draw(st.floats(0.05, 12)) * scale
        x, y = x + seg * math.cos(h), y + seg * math.sin(h)
        pts.append((x, y))
    pts = [(max(-MAX_COORD, min(MAX_COORD, a)), max(-MAX_COORD, min(MAX_COORD, b))) for a, b in pts]

    def offset(d: float) -> list[list[float]]:
        out = []
        for i, (px, py) in enumerate(pts):
            # Normal of the adjacent segments' mean direction.
            dirs = []
            for j in (i - 1, i):
                if 0 <= j < len(pts) - 1:
                    dx, dy = pts[j + 1][0] - pts[j][0], pts[j + 1][1] - pts[j][1]
                    n = math.hypot(dx, dy) or 1.0
                    dirs.append((dx / n, dy / n))
            ux, uy = sum(d_[0] for d_ in dirs), sum(d_[1] for d_ in dirs)
            n = math.hypot(ux, uy) or 1.0
            out.append([px - d * uy / n, py + d * ux / n])
        return out

    widths = st.one_of(st.floats(0.45, 3), st.floats(0.02, 3))  # the formation is 0.8 m wide at 180 deg
    w_left, w_right = draw(widths), draw(widths)
    walls = [
        {"points": offset(w_left), "solid": "left"},
        {"points": offset(-w_right), "solid": "right"},
    ]
    mistake = draw(st.sampled_from(["none"] * 4 + ["drop", "reverse", "reverse_keep_side", "flip", "move", "cross"]))
    i = draw(st.integers(0, 1))
    if mistake == "drop":
        walls.pop(i)
    elif mistake == "reverse":  # the same wall walked backwards, its solid side swapped to match
        walls[i] = {"points": walls[i]["points"][::-1], "solid": "right" if walls[i]["solid"] == "left" else "left"}
    elif mistake == "reverse_keep_side":
        walls[i]["points"] = walls[i]["points"][::-1]
    elif mistake == "flip":
        walls[i]["solid"] = "right" if walls[i]["solid"] == "left" else "left"
    elif mistake == "move":
        k = draw(st.integers(0, len(walls[i]["points"]) - 1))
        walls[i]["points"][k] = [draw(COORDS), draw(COORDS)]
    elif mistake == "cross":  # a wall across the corridor
        walls.append({"points": [offset(w_left + 0.5)[-1], offset(-w_right - 0.5)[0]], "solid": draw(SIDES)})
    g = {"kind": "walls", "walls": walls, "centerline": [list(p) for p in pts]}
    if draw(st.booleans()):
        g["start_s"] = draw(st.one_of(st.floats(0, 2), st.floats(-1, 50)))
    if draw(st.booleans()):
        g["exit_s"] = draw(st.one_of(st.floats(0.5, 50), st.floats(-1, 1e3)))
    return g, mistake


def _cross(o, a, b) -> float:
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def _segments_cross(p, q, r, s) -> bool:
    """Segments pq and rs properly cross (each one's ends strictly on both sides of the other)."""
    d1, d2, d3, d4 = _cross(r, s, p), _cross(r, s, q), _cross(p, q, r), _cross(p, q, s)
    return d1 * d2 < 0 and d3 * d4 < 0


def _self_intersects(points) -> bool:
    segs = list(zip(points, points[1:]))
    return any(_segments_cross(*segs[i], *segs[j]) for i in range(len(segs)) for j in range(i + 2, len(segs)))


def _polyline_length(points) -> float:
    return sum(math.dist(a, b) for a, b in zip(points, points[1:]))


def _check_accepted_course(env, obs, info) -> None:
    """An accepted gallery is one an episode can be run in: the formation starts clear of the
    walls, the exit lies on the centre line, no wall crosses itself."""
    c = env.course
    assert info["collisions"] == 0, f"the formation starts in collision ({info['collisions']} agents)"
    length = _polyline_length(c["centerline"])
    assert c["exit_s"] <= length * (1 + 1e-6), f"exit_s = {c['exit_s']} is past the centre line's end ({length})"
    crossing = [i for i, w in enumerate(c["walls"]) if _self_intersects(w)]
    assert not crossing, f"walls {crossing} cross themselves"


@_settings(200)
@given(
    gallery=st.one_of(corridor_gallery(), corridor_gallery(), raw_gallery()),
    linkage=st.sampled_from(["2link", "3link"]),
    seed=SEEDS,
    n_steps=st.integers(1, 4),
    act_seed=st.integers(0, 2**16),
    style=ACTION_STYLES,
)
def test_explicit_walls_are_refused_or_simulate_finitely(gallery, linkage, seed, n_steps, act_seed, style):
    gallery, label = gallery
    try:
        with _no_panics("GalleryEnv(gallery=walls)"):
            env = vl_gym.GalleryEnv(gallery=copy.deepcopy(gallery), linkage=linkage)
    except vl_gym.ConfigError as e:
        assert e.key.startswith("gallery"), f"ConfigError blames {e.key!r}, not the gallery: {e}"
        refused = e.key
        event(f"walls ({label}) refused: {e.key}")
    else:
        event(f"walls ({label}) accepted")
        refused = None
        _run_finite(env, seed, n_steps, act_seed, style, "accepted walls")
        obs, info = env.reset(seed=seed)
        _check_accepted_course(env, obs, info)
    # The same gallery as a reset option: the same verdict, and a refusal keeps the episode.
    other = vl_gym.GalleryEnv(gallery="paper", linkage=linkage)
    other.reset(seed=0)
    before = other.state
    try:
        with _no_panics("reset(options={'gallery': walls})"):
            obs, info = other.reset(seed=seed, options={"gallery": copy.deepcopy(gallery)})
    except vl_gym.ConfigError as e:
        assert refused == e.key, f"as a reset option the gallery is refused ({e}), in the config {refused=}"
        _same_state(before, other.state, "a refused gallery option changed the state")
    else:
        assert refused is None, f"the config refuses the gallery ({refused}), a reset option takes it"
        _assert_finite("reset with the walls as option", other, obs, info)


# ---------------------------------------------------------------------------------------------
# 3. Actions

ACTION_ENVS = {
    "paper": dict(gallery="paper"),
    "random": dict(difficulty=0.8),
    "3link": dict(linkage="3link", difficulty=0.3),
    "noisy": dict(gallery="paper", disturbances={"velocity_noise_mps": 0.05}, start_noise_m=0.02),
}


@st.composite
def any_action(draw, dim: int):
    """Anything an action might be: float arrays of every width (NaN, inf, huge, subnormal),
    other dtypes, wrong shapes, scalars, strided views, Python lists and other objects."""
    shape = draw(st.sampled_from([(dim,)] * 6 + [(dim - 1,), (dim + 1,), (1, dim), (dim, 1), (0,), (), (2, dim)]))
    kind = draw(st.sampled_from(["float"] * 5 + ["dtype", "python", "strided", "object"]))
    if kind == "float":
        dtype = np.dtype(draw(st.sampled_from([np.float32, np.float64, np.float16])))
        elems = st.one_of(
            st.floats(-1.5, 1.5, width=8 * dtype.itemsize),
            hnp.from_dtype(dtype, allow_nan=True, allow_infinity=True, allow_subnormal=True),
        )
        return draw(hnp.arrays(dtype, shape, elements=elems))
    if kind == "dtype":
        dtype = draw(st.sampled_from([np.int8, np.int64, np.uint8, np.bool_, np.complex64, "U3", "M8[s]"]))
        return draw(hnp.arrays(dtype, shape))
    if kind == "strided":
        dtype = draw(st.sampled_from([np.float32, np.float64]))
        base = draw(hnp.arrays(dtype, (2 * dim,), elements=st.floats(-2, 2, width=8 * np.dtype(dtype).itemsize)))
        return base[::2] if draw(st.booleans()) else base[::-2]
    if kind == "object":
        return draw(hnp.arrays(object, shape, elements=st.one_of(st.floats(-1, 1), st.none(), st.text(max_size=1))))
    return draw(
        st.one_of(
            st.lists(st.floats(-2, 2), min_size=dim, max_size=dim),
            st.lists(st.floats(allow_nan=True), min_size=dim - 1, max_size=dim + 1),
            st.tuples(*[st.floats(-1, 1)] * dim),
            st.floats(),
            st.integers(-2, 2),
            st.none(),
            st.text(max_size=dim),
            st.just([[0.0], [0.0, 1.0]]),
            st.lists(st.one_of(st.floats(-1, 1), st.text(max_size=1)), min_size=dim, max_size=dim),
        )
    )


def _same_step(a, b, where: str) -> None:
    np.testing.assert_array_equal(a[0], b[0], err_msg=where)
    assert a[1:4] == b[1:4], where
    assert a[4] == b[4], where


def _same_state(a: dict, b: dict, where: str) -> None:
    for k in ("positions", "placeholders", "theta"):
        np.testing.assert_array_equal(a[k], b[k], err_msg=f"{where}: {k}")
    assert a["elapsed_steps"] == b["elapsed_steps"], where


def _as_applied(action) -> np.ndarray:
    """What an accepted action means: its value clipped to [-1, 1], in float32."""
    return np.clip(np.asarray(action), -1.0, 1.0).astype(np.float32)


@_settings(200)
@given(
    env_kind=st.sampled_from(sorted(ACTION_ENVS)),
    seed=SEEDS,
    warmup=st.integers(0, 5),
    act_seed=st.integers(0, 2**16),
    data=st.data(),
)
def test_any_action_steps_finitely_or_is_refused_changing_nothing(env_kind, seed, warmup, act_seed, data):
    env, twin = (vl_gym.GalleryEnv(**ACTION_ENVS[env_kind]) for _ in range(2))
    dim = env.action_space.shape[0]
    env.reset(seed=seed)
    twin.reset(seed=seed)
    for t, a in enumerate(_actions((dim,), warmup + 1, act_seed, "random")):
        if t == warmup:
            valid = a
            break
        out = env.step(a)
        _same_step(out, twin.step(a), f"warm-up step {t}")
        if out[2] or out[3]:
            return
    for k in range(data.draw(st.integers(1, 3), label="bad actions")):
        action = data.draw(any_action(dim), label=f"action {k}")
        before = env.state
        try:
            with _no_panics("step(action)"):
                out = env.step(action)
        except (ValueError, TypeError) as e:
            note(f"refused: {type(e).__name__}: {e}")
            event(f"action refused ({type(e).__name__})")
            _same_state(before, env.state, "a refused action changed the state")
            continue
        event("action accepted")
        # Accepted: finite, and the same as its clipped float32 value on the twin.
        assert np.asarray(action).dtype.kind == "f" and np.shape(action) == (dim,), f"accepted {action!r}"
        _assert_finite(f"action {action!r}", env, out[0], out[4], out[1])
        _same_step(out, twin.step(_as_applied(action)), f"accepted action {action!r} vs its clipped float32")
        if out[2] or out[3]:
            return
    # The next valid step is the twin's, which never saw the refused actions.
    _same_step(env.step(valid), twin.step(valid), "the valid step after refused actions")


@_settings(100)
@given(env_kind=st.sampled_from(sorted(ACTION_ENVS)), seed=SEEDS, data=st.data())
def test_stepping_before_reset_is_refused_and_changes_nothing(env_kind, seed, data):
    env, twin = (vl_gym.GalleryEnv(**ACTION_ENVS[env_kind]) for _ in range(2))
    dim = env.action_space.shape[0]
    action = data.draw(st.one_of(any_action(dim), hnp.arrays(np.float32, (dim,), elements=st.floats(-1, 1, width=32))))
    with pytest.raises((ValueError, TypeError, ResetNeeded)):
        with _no_panics("step before reset"):
            env.step(action)
    o1, i1 = env.reset(seed=seed)
    o2, i2 = twin.reset(seed=seed)
    np.testing.assert_array_equal(o1, o2)
    assert i1 == i2
    a = np.full(dim, 0.4, np.float32)
    _same_step(env.step(a), twin.step(a), "first step after the refused one")


@_settings(60)
@given(
    n=st.integers(1, 4),
    mode=st.sampled_from(list(AutoresetMode)),
    seed=st.integers(0, 2**32),
    data=st.data(),
)
def test_bad_batched_actions_are_refused_and_change_nothing(n, mode, seed, data):
    v, twin = (vl_gym.GalleryVectorEnv(n, autoreset_mode=mode, num_threads=1, gallery="paper") for _ in range(2))
    v.reset(seed=seed)
    twin.reset(seed=seed)
    a = np.full((n, 4), 0.3, np.float32)
    v.step(a)
    twin.step(a)
    shape = data.draw(st.sampled_from([(n, 4), (n, 4), (n, 3), (n + 1, 4), (4,), (n * 4,), (), (n, 4, 1)]))
    dtype = data.draw(st.sampled_from([np.float32, np.float64, np.int64, np.bool_]))
    bad = data.draw(hnp.arrays(dtype, shape))
    before = [v.state(i) for i in range(n)]
    try:
        with _no_panics("vector step"):
            out = v.step(bad)
    except (ValueError, TypeError):
        for i in range(n):
            _same_state(before[i], v.state(i), f"a refused batch changed row {i}")
        out, ref = v.step(a), twin.step(a)
    else:
        assert bad.dtype.kind == "f" and bad.shape == (n, 4), f"accepted {bad!r}"
        ref = twin.step(_as_applied(bad))
        assert np.isfinite(out[0]).all() and np.isfinite(out[1]).all()
    for x, y in zip(out[:4], ref[:4]):
        np.testing.assert_array_equal(x, y)


# ---------------------------------------------------------------------------------------------
# 4. Seeds and resets

RESET_ENVS = {
    "random": dict(),
    "paper_noisy": dict(gallery="paper", start_noise_m=0.02, disturbances={"velocity_noise_mps": 0.03}),
    "3link_spread": dict(linkage="3link", gallery={"kind": "random", "difficulty": 0.0, "difficulty_max": 1.0}),
    "short": dict(max_episode_steps=3, difficulty=1.0),
    "pool": dict(gallery="pool:3", difficulty=0.8),
}
BAD_OPTIONS = st.sampled_from(
    [
        {"gallery": "moon"},
        {"gallery": 5},
        {"gallery": {"kind": "random", "difficulty": 3}},
        {"gallery": {"kind": "random", "length_m": [0.8, 0.9]}},
        {"gallery": {"kind": "random", "difficulty": math.nan}},
        {"gallery": {"kind": "walls", "walls": [], "centerline": [[0, 0]]}},
        {"gallery": {"kind": "walls"}},
        {"gallery": {"kind": "suite", "name": "nope"}},
        {"gallery": "suite:nope"},
        {"gallery": "pool:0"},
        {"gallery": "pool:many"},
        {"gallery": {"kind": "pool", "size": 2, "random": {"difficulty": -1}}},
        {"gallery": "paper", "bogus": 1},
        {"bogus": None},
        {"reset_mask": np.ones(1, bool)},
    ]
)
BAD_SEEDS = st.sampled_from([-1, 2**64, 1.5, "7", True, [1, 2]])  # (numpy integers are seeds)
# A history: steps, resets (with a seed, an option or neither) and refused resets.
OPS = st.lists(
    st.one_of(
        st.tuples(st.just("steps"), st.integers(1, 6), st.sampled_from(["random", "forward", "max"])),
        st.tuples(st.just("reset"), st.one_of(st.none(), SEEDS), st.sampled_from([None, "paper", "random"])),
        st.tuples(st.just("bad_options"), st.one_of(st.none(), SEEDS), BAD_OPTIONS),
        st.tuples(st.just("bad_seed"), BAD_SEEDS, st.none()),
    ),
    max_size=6,
)


def _refused_reset(env, seed, options) -> None:
    """A reset that must be refused; it changes neither the episode nor the RNGs."""
    state, course = env.state, env.course
    rng_state = copy.deepcopy(env.np_random.bit_generator.state)  # (an unseeded env draws its RNG now)
    with pytest.raises((ValueError, TypeError, OverflowError, gymnasium.error.Error)) as e:
        with _no_panics("refused reset"):
            env.reset(seed=seed, options=copy.deepcopy(options))
    note(f"refused reset({seed=!r}, {options=!r}): {type(e.value).__name__}: {e.value}")
    _same_state(state, env.state, "a refused reset changed the state")
    assert env.course == course, "a refused reset changed the course"
    assert env.np_random.bit_generator.state == rng_state, "a refused reset changed env.np_random"


def _play(env, ops, act_seed: int) -> None:
    dim = env.action_space.shape
    for op, arg, extra in ops:
        if op == "steps":
            for a in _actions(dim, arg, act_seed, extra):
                try:
                    *_, te, tr, _ = env.step(a)
                except ResetNeeded:
                    break
                if te or tr:
                    break
        elif op == "reset":
            env.reset(seed=arg, options=None if extra is None else {"gallery": extra})
        elif op == "bad_options":
            _refused_reset(env, arg, extra)
        else:
            _refused_reset(env, arg, None)


@_settings(100)
@given(env_kind=st.sampled_from(sorted(RESET_ENVS)), seed=SEEDS, ops=OPS, act_seed=st.integers(0, 2**16))
def test_same_seed_same_reset_whatever_the_history(env_kind, seed, ops, act_seed):
    env = vl_gym.GalleryEnv(**RESET_ENVS[env_kind])
    env.reset(seed=0)  # the refused-reset checks compare states, so start an episode
    _play(env, ops, act_seed)
    obs, info = env.reset(seed=seed)
    fresh = vl_gym.GalleryEnv(**RESET_ENVS[env_kind])
    ref_obs, ref_info = fresh.reset(seed=seed)
    np.testing.assert_array_equal(obs, ref_obs)
    assert info == ref_info
    assert env.course == fresh.course
    _same_state(env.state, fresh.state, "after the seeded reset")
    # And the episodes go on alike (the per-step noise draws from the reset's RNG).
    for t, a in enumerate(_actions(env.action_space.shape, 3, act_seed, "random")):
        out = env.step(a)
        _same_step(out, fresh.step(a), f"step {t} after the seeded reset")
        if out[2] or out[3]:
            break


@_settings(100)
@given(
    env_kind=st.sampled_from(sorted(RESET_ENVS)),
    seed=SEEDS,
    n_steps=st.integers(0, 5),
    bad=st.one_of(
        st.tuples(st.one_of(st.none(), SEEDS), BAD_OPTIONS),
        st.tuples(BAD_SEEDS, st.none()),
    ),
    act_seed=st.integers(0, 2**16),
)
def test_refused_reset_leaves_episode_and_rng_untouched(env_kind, seed, n_steps, bad, act_seed):
    env, twin = (vl_gym.GalleryEnv(**RESET_ENVS[env_kind]) for _ in range(2))
    env.reset(seed=seed)
    twin.reset(seed=seed)
    acts = _actions(env.action_space.shape, n_steps + 1, act_seed, "random")
    ended = False
    for a in acts[:-1]:
        out = env.step(a)
        twin.step(a)
        if out[2] or out[3]:
            ended = True
            break
    _refused_reset(env, *bad)
    # The episode goes on as the twin's (or both need a reset) ...
    if ended:
        for e in (env, twin):
            with pytest.raises(ResetNeeded):
                e.step(acts[-1])
    else:
        _same_step(env.step(acts[-1]), twin.step(acts[-1]), "the step after a refused reset")
    # ... and the next unseeded reset draws the same gallery and start from the RNG.
    o1, i1 = env.reset()
    o2, i2 = twin.reset()
    np.testing.assert_array_equal(o1, o2)
    assert i1 == i2 and env.course == twin.course


@st.composite
def bad_vector_reset(draw, n: int):
    """A vector reset that must be refused: a bad mask, seed or gallery."""
    kind = draw(st.sampled_from(["mask", "seed", "gallery"]))
    seed, options = draw(st.one_of(st.none(), st.integers(0, 2**32))), {}
    if kind == "mask":
        options["reset_mask"] = draw(
            st.one_of(
                hnp.arrays(st.sampled_from([np.int64, np.float32, np.uint8]), (n,)),
                hnp.arrays(np.bool_, st.sampled_from([(n + 1,), (1, n), ()])),
                st.just(np.zeros(n, bool)),
                st.lists(st.booleans(), min_size=n, max_size=n),
            )
        )
    elif kind == "seed":
        seed = draw(
            st.one_of(
                st.sampled_from([-1, 1.5, "7", True, 2**64, 2**64 - n + 1]),
                st.lists(st.integers(0, 9), min_size=n + 1, max_size=n + 2),
                st.lists(st.sampled_from([-1, 0.5, 2**64]), min_size=n, max_size=n),
            )
        )
    else:
        options["gallery"] = draw(BAD_OPTIONS.filter(lambda o: set(o) == {"gallery"}))["gallery"]
    if draw(st.booleans()) and kind != "mask":
        options["reset_mask"] = np.ones(n, bool)
    return seed, options


@_settings(100)
@given(
    n=st.integers(1, 4),
    mode=st.sampled_from(list(AutoresetMode)),
    seed=st.integers(0, 2**32),
    data=st.data(),
)
def test_refused_vector_reset_changes_nothing(n, mode, seed, data):
    v, twin = (vl_gym.GalleryVectorEnv(n, autoreset_mode=mode, num_threads=1, start_noise_m=0.01) for _ in range(2))
    v.reset(seed=seed)
    twin.reset(seed=seed)
    a = np.full((n, 4), 0.3, np.float32)
    v.step(a)
    twin.step(a)
    bad_seed, options = data.draw(bad_vector_reset(n))
    before = [(v.state(i), v.course(i)) for i in range(n)]
    with pytest.raises((ValueError, TypeError)):
        with _no_panics("refused vector reset"):
            v.reset(seed=bad_seed, options=options)
    for i in range(n):
        _same_state(before[i][0], v.state(i), f"a refused reset changed row {i}")
        assert v.course(i) == before[i][1]
    for x, y in zip(v.step(a)[:4], twin.step(a)[:4]):
        np.testing.assert_array_equal(x, y)
    # The RNGs too: unseeded resets draw the same galleries and starts.
    np.testing.assert_array_equal(v.reset()[0], twin.reset()[0])


# ---------------------------------------------------------------------------------------------
# 5. Single == batched

VECTOR_CONFIGS = st.fixed_dictionaries(
    {
        "gallery": st.sampled_from(["random", "random", "paper"]),
        "linkage": st.sampled_from(["2link", "3link"]),
        "max_episode_steps": st.one_of(st.integers(1, 10), st.integers(1, 10), st.none()),
        "terminate_on_collision": st.booleans(),
        "start_noise_m": st.sampled_from([0.0, 0.0, 0.02]),
        "disturbances": st.fixed_dictionaries({"velocity_noise_mps": st.sampled_from([0.0, 0.0, 0.05])}),
    }
)


class _Rows:
    """The singles a vector env's rows must equal, with SyncVectorEnv's autoreset bookkeeping."""

    def __init__(self, cfg: dict, n: int, mode: AutoresetMode):
        self.cfg, self.mode = cfg, mode
        self.envs = [vl_gym.GalleryEnv(config=cfg) for _ in range(n)]
        self.pending = np.zeros(n, bool)  # NEXT_STEP: autoresets at its next step
        self.ended = np.zeros(n, bool)  # DISABLED: needs a masked reset
        self.obs = None

    def check_reset(self, vobs, vinfo, seeds, mask) -> None:
        rows = np.ones(len(self.envs), bool) if mask is None else mask
        prev = self.obs
        self.obs = vobs.copy()
        for i, env in enumerate(self.envs):
            assert vinfo[f"_{vl_gym.INFO_KEYS[0]}"][i] == rows[i]
            if not rows[i]:
                np.testing.assert_array_equal(vobs[i], prev[i], err_msg=f"unmasked row {i} changed")
                assert all(vinfo[k][i] == 0 for k in vl_gym.INFO_KEYS), f"unmasked row {i}'s info is not 0"
                continue
            o, info = env.reset(seed=seeds[i])
            self.pending[i] = self.ended[i] = False
            np.testing.assert_array_equal(vobs[i], o, err_msg=f"reset row {i}")
            assert {k: vinfo[k][i] for k in INFO_NAMES} == info, f"reset row {i}'s info"
            if seeds[i] is not None:  # the same as a fresh env's reset with that seed
                fo, finfo = vl_gym.GalleryEnv(config=self.cfg).reset(seed=seeds[i])
                np.testing.assert_array_equal(vobs[i], fo, err_msg=f"reset row {i} vs a fresh env")
                assert finfo == info

    def check_step(self, actions, out, t: int) -> None:
        vobs, vrew, vterm, vtrunc, vinfo = out
        self.obs = vobs.copy()
        for i, env in enumerate(self.envs):
            where = f"step {t} row {i}"
            if self.pending[i]:
                o, info = env.reset()
                r, te, tr = 0.0, False, False
                self.pending[i] = False
            else:
                o, r, te, tr, info = env.step(actions[i])
                if (te or tr) and self.mode == AutoresetMode.SAME_STEP:
                    assert vinfo["_final_obs"][i], where
                    np.testing.assert_array_equal(vinfo["final_obs"][i], o, err_msg=f"{where}: final_obs")
                    final = {k: vinfo["final_info"][k][i] for k in INFO_NAMES}
                    assert final == info, f"{where}: final_info"
                    o, info = env.reset()
                elif te or tr:
                    self.pending[i] = self.mode == AutoresetMode.NEXT_STEP
                    self.ended[i] = self.mode == AutoresetMode.DISABLED
            if te or tr:
                event(f"{self.mode.value}: an episode ended")
            np.testing.assert_array_equal(vobs[i], o, err_msg=f"{where}: obs")
            assert (vrew[i], vterm[i], vtrunc[i]) == (r, te, tr), f"{where}: reward/terminated/truncated"
            assert {k: vinfo[k][i] for k in INFO_NAMES} == info, f"{where}: info"
        if self.mode == AutoresetMode.SAME_STEP and "_final_obs" in vinfo:
            assert vinfo["_final_obs"].tolist() == (vterm | vtrunc).tolist()


@_settings(100)
@given(
    n=st.integers(1, 6),
    mode=st.sampled_from(list(AutoresetMode)),
    threads=st.integers(1, 3),
    cfg=VECTOR_CONFIGS,
    difficulty=st.floats(0, 1),
    seed=st.one_of(st.integers(0, 2**32), st.lists(st.integers(0, 2**64 - 1), min_size=6, max_size=6)),
    n_steps=st.integers(1, 30),
    act_seed=st.integers(0, 2**16),
    style=st.sampled_from(["random", "forward"]),
    data=st.data(),
)
def test_vector_rows_are_single_envs(n, mode, threads, cfg, difficulty, seed, n_steps, act_seed, style, data):
    cfg = dict(cfg)
    if cfg["gallery"] == "random":
        cfg["difficulty"] = difficulty
    full = vl_gym.build_env_config(**cfg)
    v = vl_gym.GalleryVectorEnv(n, autoreset_mode=mode, num_threads=threads, config=full)
    rows = _Rows(full, n, mode)
    seeds = [seed + i for i in range(n)] if isinstance(seed, int) else seed[:n]
    obs, info = v.reset(seed=seed if isinstance(seed, int) else seeds)
    rows.check_reset(obs, info, seeds, None)
    for t, a in enumerate(_actions((n, v.single_action_space.shape[0]), n_steps, act_seed, style)):
        # A masked reset now and then, and always of the rows that ended without autoreset.
        extra = data.draw(st.one_of(st.none(), hnp.arrays(np.bool_, (n,))), label=f"reset mask before step {t}")
        mask = rows.ended | (extra if extra is not None else False)
        if mask.any():
            mseeds = data.draw(st.lists(st.one_of(st.none(), SEEDS), min_size=n, max_size=n), label="mask seeds")
            obs, info = v.reset(seed=mseeds, options={"reset_mask": mask.copy()})
            note(f"step {t}: reset mask {mask.tolist()}, seeds {mseeds}")
            rows.check_reset(obs, info, mseeds, mask)
            event(f"{mode.value}: masked reset")
        rows.check_step(a, v.step(a), t)


ONE_LINK = {"n_agents": 5, "links": [{"agents": [0, 1, 2, 3, 4], "spacing_m": 0.1}]}


def _longest_course_m(gallery: dict) -> float:
    g = gallery.get("random", gallery)
    return g.get("max_sections", 1) * g.get("length_m", [0, 0])[1]


@_settings(20)  # the oracle plans each course: about a second an example
@given(
    base=st.sampled_from(sorted(BASES)),
    perturbations=PERTURBATIONS,
    one_link=st.booleans(),
    seed=st.integers(0, 2**16),
    n_steps=st.integers(1, 3),
)
def test_every_planner_flies_every_accepted_config_with_finite_actions(base, perturbations, one_link, seed, n_steps):
    cfg, _, values = _perturbed(base, perturbations)
    if one_link:
        cfg["linkage"] = ONE_LINK
    note(f"changed: {values}, one link: {one_link}")
    try:
        env = vl_gym.GalleryVectorEnv(2, config=cfg)
    except vl_gym.ConfigError:
        assume(False)  # refusals are the test above's
    # The oracle plans the whole course at its first step; keep that to seconds.
    assume(_longest_course_m(env.config["gallery"]) <= 40)
    for planner_class in (PaperSchedule, GeometricPlanner, CentreLinePlanner, OraclePlanner):
        planner = planner_class(env)
        obs, _ = env.reset(seed=seed)
        for _ in range(n_steps):
            with _no_panics(f"{planner_class.__name__}.predict"):
                action, _ = planner.predict(obs, deterministic=True)
            assert action.shape == env.action_space.shape and np.isfinite(action).all(), (planner_class, action)
            obs, *_ = env.step(action)
