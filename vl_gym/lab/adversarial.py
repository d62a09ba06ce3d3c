"""Adversarial evaluation (``vl-gym evaluate --adversarial N``): galleries nobody tuned for.

1. **Certified mutants.** The suite's galleries and random ones of every family and difficulty
   (seeded from the ``"adversarial"`` streams of :mod:`vl_gym.lab.seeds`, disjoint from every
   training and evaluation stream) are mutated by one to three moves of
   :mod:`vl_gym.lab.mutants` (move wall vertices, shorten ramps, shift and narrow necks, thin
   walls, widen halls, bend and lengthen the course, insert, move and widen pillars). A mutant
   is kept when the passability certificate passes it with at least ``MIN_MARGIN_M`` of
   clearance, until ``N`` are kept.
2. **Hill-climbing against a target** (the learned policy, else GeometricPlanner): the
   mutants it passes with the least clearance are mutated again, generation by generation, and
   a child replaces its parent when it is certified and the target flies it with less
   clearance (a failure counts as the least). The climbed galleries are flown by every planner
   too: a planner that is an upper bound must still pass them.

The certificate runs on a coarse lattice (``CHECK``): a "passable" verdict is never wrong on
any lattice, so a coarse one only rejects some passable mutants.
"""

from __future__ import annotations

import json
import os
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

from ..certificate import check_gallery
from ..config import FAMILIES, ConfigError
from ..envs import GalleryEnv
from . import mutants
from .rollout import run_batch
from .seeds import stream_seeds

CHECK = {"step_s_m": 0.1, "step_lateral_m": 0.04, "step_heading_deg": 10.0, "step_theta_deg": 10.0}
MIN_MARGIN_M = 0.02
DIFFICULTIES = (0.0, 0.5, 1.0)


def parents(
    env_kwargs: dict,
    suite: list[str],
    n_random: int,
    seed: int,
    purpose: str = "adversarial",
    generator: dict | None = None,
) -> list[tuple[str, dict]]:
    """(label, walls gallery) of the suite's galleries and ``n_random`` random ones (families
    and difficulties in turn, seeded from ``purpose``'s streams; the other settings of the
    ``generator`` config, if given), each as the env builds it."""
    out = []
    for name in suite:
        out.append((name, mutants.walls_gallery(GalleryEnv(gallery=f"suite:{name}", **env_kwargs).course)))
    strata = [(f, d) for f in FAMILIES for d in DIFFICULTIES]
    for i, s in enumerate(stream_seeds(seed, n_random, purpose) if n_random else []):
        fam, d = strata[i % len(strata)]
        keep = {k: v for k, v in (generator or {}).items() if k not in ("kind", "difficulty", "difficulty_max")}
        gallery = {**keep, "kind": "random", "difficulty": d, "families": {f: float(f == fam) for f in FAMILIES}}
        env = GalleryEnv(gallery=gallery, **env_kwargs)
        env.reset(seed=s)
        out.append((f"{fam} d={d:g} #{i}", mutants.walls_gallery(env.course)))
    return out


def certificate(gallery: dict, env_kwargs: dict) -> dict | None:
    """The certificate of ``gallery`` (None if the gallery is invalid: walls that cross)."""
    try:
        return check_gallery(gallery, check=CHECK, **env_kwargs)
    except ConfigError:
        return None


def certified(cert: dict | None) -> bool:
    return cert is not None and cert["passable"] and cert["margin_m"] >= MIN_MARGIN_M


def mutant(parent: tuple[str, dict], rng: np.random.Generator) -> dict | None:
    """One to three moves of ``parent``: {"gallery", "parent", "moves"}; None if a move found
    nothing to change. (Walls that cross each other the core refuses, so they are not certified.)"""
    label, g = parent
    moves = []
    for _ in range(int(rng.integers(1, 4))):
        g, what = mutants.mutate(g, rng)
        if g is None:
            return None
        moves.append(what)
    return {"gallery": g, "parent": label, "moves": moves}


def margins(galleries: list[dict], env_kwargs: dict) -> list[float | None]:
    """Each gallery's certified margin (m), or None where it is not certified with
    ``MIN_MARGIN_M``; on every core (the certificate releases the GIL)."""
    with ThreadPoolExecutor(max_workers=os.cpu_count() or 1) as pool:
        certs = list(pool.map(lambda g: certificate(g, env_kwargs), galleries))
    return [c["margin_m"] if certified(c) else None for c in certs]


def certified_mutants(
    n: int,
    env_kwargs: dict,
    suite: list[str],
    seed: int = 0,
    log=print,
    max_tries: int | None = None,
    progress: bool | None = None,
) -> tuple[list[dict], int]:
    """``n`` certified mutants (each {"gallery", "parent", "moves", "margin_m"}) and how many
    candidates were tried. Raises if ``max_tries`` (default 20 n) pass without ``n`` kept.
    ``progress``: a bar of the mutants certified (:mod:`vl_gym.lab.progress`)."""
    from .progress import bar

    rng = np.random.default_rng(stream_seeds(seed, 1, "adversarial")[0])
    pool = parents(env_kwargs, suite, max(n // 4, 12), seed + 1)
    kept: list[dict] = []
    t0, tried, batch, max_tries = time.perf_counter(), 0, 4 * (os.cpu_count() or 1), max_tries or 20 * n
    with bar(n, "certified mutants", progress, unit="mutant") as shown:
        while len(kept) < n:
            if tried >= max_tries:
                raise RuntimeError(f"only {len(kept)} of {tried} mutants certified; wanted {n}")
            candidates = [m for m in (mutant(pool[rng.integers(len(pool))], rng) for _ in range(batch)) if m]
            tried += len(candidates)
            found = margins([c["gallery"] for c in candidates], env_kwargs)
            kept += [{**c, "margin_m": m} for c, m in zip(candidates, found) if m is not None]
            shown.update(min(len(kept), n) - shown.n)
            log(f"adversarial: {min(len(kept), n)}/{n} certified of {tried} tried, {time.perf_counter() - t0:.0f} s")
    return kept[:n], tried


def _scores(rows: list[dict]) -> np.ndarray:
    """A target's clearance on each gallery; a failure counts as −1 m."""
    return np.array([r["min_clearance_m"] if r["success"] else -1.0 for r in rows])


def climb(
    fly,
    pool: list[dict],
    env_kwargs: dict,
    seed: int = 0,
    size: int = 32,
    generations: int = 4,
    log=print,
    progress: bool | None = None,
) -> list[dict]:
    """Hill-climbing from the ``size`` galleries of ``pool`` the target passes with the least
    clearance: ``fly(galleries) -> rows`` flies the target. Returns the climbed galleries, each
    with its ``score`` (the target's clearance, −1 a failure). ``progress``: a bar of the generations."""
    from .progress import bar

    rng = np.random.default_rng(stream_seeds(seed, 2, "adversarial")[1])
    scores = _scores(fly([m["gallery"] for m in pool]))
    order = np.argsort(np.where(scores < 0, np.inf, scores))[:size]
    population = [{**pool[i], "score": float(scores[i])} for i in order if scores[i] >= 0]
    shown = bar(generations, "adversarial climb", progress, unit="generation")
    for gen in range(generations):
        children = {}
        for i, m in enumerate(population):
            child = mutant((m["parent"], m["gallery"]), rng) if m["score"] >= 0 else None
            if child:
                children[i] = {**child, "moves": m["moves"] + child["moves"]}
        found = margins([c["gallery"] for c in children.values()], env_kwargs)
        ok = {i: mg for i, mg in zip(children, found) if mg is not None}
        for (i, mg), sc in zip(ok.items(), _scores(fly([children[i]["gallery"] for i in ok])) if ok else []):
            if sc < population[i]["score"]:
                population[i] = {**children[i], "margin_m": mg, "score": float(sc)}
        failed = sum(m["score"] < 0 for m in population)
        shown.update(1)
        log(f"adversarial climb {gen + 1}/{generations}: {failed}/{len(population)} failed by the target")
    shown.close()
    return population


def fly_all(make, env_kwargs: dict, galleries: list[dict], seed: int, record: int = 0):
    """Rows (and the first ``record`` trajectories) of ``make``'s planner on each gallery."""
    return run_batch(make, env_kwargs, seed, len(galleries), record=record, galleries=[(g, seed) for g in galleries])


def evaluate_adversarial(
    makers: dict,
    env_kwargs: dict,
    suite: list[str],
    n: int,
    out,
    seed: int = 0,
    episode_seed: int = 0,
    log=print,
    progress: bool | None = None,
) -> tuple[dict, list[dict], list[Path]]:
    """Every planner of ``makers`` on ``n`` certified mutants and on the galleries climbed
    against the target (``learned`` if there, else ``geometric``). Returns per-set results
    ({set: {planner: rows}}), the galleries (each with its set), and the worst galleries'
    figure paths; writes ``adversarial_galleries.json`` to ``out``. ``progress``: bars of the
    certification and the climb (:mod:`vl_gym.lab.progress`)."""
    from . import plots

    t0 = time.perf_counter()
    pool, tried = certified_mutants(n, env_kwargs, suite, seed, log, progress=progress)
    target = "learned" if "learned" in makers else "geometric"
    fly_target = lambda gals: fly_all(makers[target], env_kwargs, gals, episode_seed)[0]  # noqa: E731
    climbed = climb(fly_target, pool, env_kwargs, seed, size=min(32, n), log=log, progress=progress)
    sets = {"adversarial": pool, "climbed": climbed}
    if not climbed:
        log(f"adversarial: nothing to climb, {target} fails every certified mutant")
        del sets["climbed"]
    rows = {}
    for name, gals in sets.items():
        rows[name] = {
            p: fly_all(make, env_kwargs, [m["gallery"] for m in gals], episode_seed)[0] for p, make in makers.items()
        }
        line = ", ".join(f"{p} {np.mean([r['success'] for r in rs]):.3f}" for p, rs in rows[name].items())
        log(f"{name} ({len(gals)} galleries): {line}")
    # The worst: the galleries most planners fail, then the least clearance of any.
    figs = []
    for name, gals in sets.items():
        failures = np.sum([[1 - r["success"] for r in rs] for rs in rows[name].values()], axis=0)
        clearance = np.min([[r["min_clearance_m"] for r in rs] for rs in rows[name].values()], axis=0)
        worst = sorted(range(len(gals)), key=lambda i: (-failures[i], clearance[i]))[:6]
        trajs = {
            p: fly_all(make, env_kwargs, [gals[i]["gallery"] for i in worst], episode_seed, len(worst))[1]
            for p, make in makers.items()
        }
        blocks = [
            (f"{gals[i]['parent']}: {'; '.join(gals[i]['moves'])}", [(p, trajs[p][k]) for p in makers])
            for k, i in enumerate(worst)
        ]
        figs += plots.save_footprint_pages(blocks, out, f"adversarial_{name}", f"The worst {name} galleries")
    galleries = [{**m, "set": name} for name, gals in sets.items() for m in gals]
    Path(out, "adversarial_galleries.json").write_text(json.dumps(galleries))
    log(f"adversarial: {tried} mutants tried for {n} certified, {time.perf_counter() - t0:.0f} s in all")
    return {"rows": rows, "tried": tried, "target": target}, galleries, figs
