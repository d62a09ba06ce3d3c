"""Scale out over seeds and hyperparameters with Ray Tune (``vl-gym sweep``, ``training/sweep.py``).

    vl-gym sweep --config configs/train/sweep.toml [--address ray://host:10001] [--resume]

Each trial trains (``vl_gym.lab.train``) and evaluates (``vl_gym.lab.evaluate``) one point of the
grid; each trial's start and end are printed as they happen, and the results are gathered into
``<runs_dir>/<name>/results.csv`` and ``results.md`` (one row per metric, a column per trial,
then the mean and its 95 % interval). ``--resume`` restores an interrupted study from
``<runs_dir>/<name>/ray/<name>`` (Ray Tune's ``Tuner.restore``): finished trials are kept, the
unfinished ones run again, their training resuming from their run folders.
``ray.init()`` starts a local cluster unless ``--address`` names one to join. Needs the
``distributed`` extra: ``pip install vl-gym[distributed]``.
"""

from __future__ import annotations

import csv
import itertools
import json
from dataclasses import asdict
from pathlib import Path
from typing import Any

from ..config import config_error, read_config_file
from .evaluate import check_settings, t_interval


def _set(cfg: dict[str, Any], dotted: str, value: Any) -> None:
    keys = dotted.split(".")
    for i, k in enumerate(keys[:-1]):
        cfg = cfg.setdefault(k, {})
        if not isinstance(cfg, dict):
            raise config_error(dotted, f"{'.'.join(keys[: i + 1])} is not a table")
    cfg[keys[-1]] = value


def load_sweep(path: str | Path) -> dict[str, Any]:
    """The sweep config: ``base`` (a training config), ``name``, overrides, ``[grid]`` of
    dotted keys to lists, and ``[evaluate]`` settings."""
    raw = read_config_file(path)
    allowed = {"name", "base", "grid", "evaluate", "overrides", "cpus_per_trial"}
    unknown = set(raw) - allowed
    if unknown:
        raise config_error(sorted(unknown)[0], f"unknown sweep key; expected one of {sorted(allowed)}")
    for key in ("base", "grid"):
        if key not in raw:
            raise config_error(key, "missing: a sweep config needs 'base' (a training config) and a [grid] table")
    for key, kind in (("name", str), ("base", str), ("grid", dict), ("overrides", dict), ("evaluate", dict)):
        if not isinstance(raw.get(key, kind()), kind):
            raise config_error(key, f"must be {'a string' if kind is str else 'a table'}, got {raw[key]!r}")
    for k, v in raw["grid"].items():
        if not isinstance(v, list) or not v:
            raise config_error(f"grid.{k}", "must be a non-empty list")
    cpus = raw.get("cpus_per_trial", 1)
    if isinstance(cpus, bool) or not isinstance(cpus, int) or cpus < 1:
        raise config_error("cpus_per_trial", f"must be a positive integer, got {cpus!r}")
    # The evaluation settings are checked now, not after each trial's training.
    ev = {"n_galleries": 10, "difficulties": [0.5], **raw.get("evaluate", {})}
    unknown = set(ev) - {"n_galleries", "difficulties", "suite", "adversarial"}
    if unknown:
        expected = "n_galleries, difficulties, suite or adversarial"
        raise config_error(f"evaluate.{sorted(unknown)[0]}", f"unknown key; expected {expected}")
    check_settings(
        ev["n_galleries"], ev["difficulties"], ev.get("suite"), ev.get("adversarial", 0), lambda key: f"evaluate.{key}"
    )
    base = Path(raw["base"])
    if not base.is_absolute():
        base = (Path(path).parent / base).resolve() if not base.exists() else base.resolve()
    if not base.is_file():
        raise config_error("base", f"file {str(base)!r} does not exist")
    return {
        "name": raw.get("name", "sweep"),
        "base": str(base),
        "grid": raw["grid"],
        "overrides": raw.get("overrides", {}),
        "evaluate": ev,
        "cpus_per_trial": cpus,
    }


def trial_configs(sweep: dict[str, Any], runs_dir: Path) -> list[dict[str, Any]]:
    """One training config per grid point (the Cartesian product), each in its own run dir."""
    from .train_config import load_train_config

    base = load_train_config(sweep["base"])
    keys = list(sweep["grid"])
    out = []
    for values in itertools.product(*(sweep["grid"][k] for k in keys)):
        cfg = asdict(base)  # a deep copy, as a dict
        point = dict(zip(keys, values))
        for k, v in {**sweep["overrides"], **point}.items():
            _set(cfg, k, v)
        cfg["name"] = "_".join(f"{k.split('.')[-1]}={v}" for k, v in point.items())
        cfg["runs_dir"] = str(runs_dir / "trials")
        cfg["num_threads"] = sweep["cpus_per_trial"]
        out.append({"point": point, "train": load_train_config(None, **cfg), "evaluate": sweep["evaluate"]})
    return out


def run_trial(spec: dict[str, Any]) -> dict[str, Any]:
    """Train and evaluate one grid point; return its metrics: the learned policy's per set
    (``<set>/success``, ...) and every other planner's success beside it (``<set>/<planner>_success``)."""
    from .evaluate import evaluate
    from .train import train

    folder = Path(spec["train"].runs_dir) / spec["train"].name
    # A resumed study's trial finishes what its interrupted run left (or starts it afresh).
    resume = str(folder) if spec.get("resume") and (folder / "config.json").exists() else None
    run = train(spec["train"], resume=resume, progress=False)
    ev = spec["evaluate"]
    sets = {"suite": ev.get("suite"), "adversarial": ev.get("adversarial", 0)}
    evaluate(str(run / "model.zip"), ev["n_galleries"], tuple(ev["difficulties"]), out=run, progress=False, **sets)
    rows = list(csv.DictReader(open(run / "summary.csv")))
    metrics = {**spec["point"], **json.loads((run / "summary.json").read_text())}
    for r in rows:
        if r["planner"] == "learned":
            tag = r["galleries"].replace(" ", "_")  # suite, random, paper, random/<family>_d=<d>
            metrics[f"{tag}/success"] = float(r["success_mean"])
            metrics[f"{tag}/coverage_m"] = float(r["coverage_m_mean"])
            if tag == "paper":
                metrics["paper/time_to_exit_s"] = float(r["time_to_exit_s_mean"])
                metrics["paper/collisions"] = float(r["collisions_mean"])
    result = json.loads((run / "evaluation.json").read_text())
    for tag in ("suite", "random", "adversarial", "climbed"):
        for planner, success in result.get(tag, {}).items():
            key = f"{tag}/success" if planner == "learned" else f"{tag}/{planner}_success"
            metrics.setdefault(key, success)  # (the learned policy's suite and random: from summary.csv)
    metrics["time/vs_geometric"] = result["time_to_exit_vs_geometric"]["learned"]
    metrics["time/vs_bound"] = result["time_to_exit_vs_bound"]["learned"]
    return metrics


def mean_ci(rows: list[dict[str, Any]], keys: list[str]) -> dict[str, tuple[float, float, float]]:
    """Mean and 95 % confidence interval (Student's t) over the trials of each metric (``/``) key."""
    out = {}
    for k in keys:
        v = [float(r[k]) for r in rows if "/" in k and r.get(k) not in (None, "")]
        if v:
            out[k] = t_interval(v)
    return out


def _fmt(v: Any) -> str:
    """A table cell: three decimals, or whole numbers from 100 up (throughput, seconds)."""
    try:
        x = float(v)
    except (TypeError, ValueError):
        return str(v)
    if x != x:
        return "n/a"
    return f"{x:,.0f}" if abs(x) >= 100 else f"{x:.3f}"


def trial_label(row: dict[str, Any], grid: list[str]) -> str:
    """A trial's column: its grid point, e.g. ``seed=1`` (``seed=1, lr=0.001`` for two keys)."""
    return ", ".join(f"{k.split('.')[-1]}={row.get(k, '?')}" for k in grid)


def results_markdown(name: str, rows: list[dict[str, Any]], grid: list[str], keys: list[str]) -> str:
    """``results.md``: one row per metric of ``keys`` (the grid's own keys left out), one column
    per trial (labelled by its grid point, in grid order), then the mean over the trials and its
    95 % confidence interval (Student's t; none with one trial)."""
    rows = sorted(rows, key=lambda r: tuple(str(r.get(k, "")) for k in grid))
    labels = [trial_label(r, grid) for r in rows]
    stats = mean_ci(rows, keys)
    md = [
        f"# {name}: {len(rows)} trials",
        "",
        "One row per metric; a column per trial (its grid point), then the mean over the trials and the "
        "95 % confidence interval of the mean (Student's t).",
        "",
        "| metric | " + " | ".join(labels) + " | mean | 95 % interval |",
        "|---|" + "---:|" * (len(labels) + 2),
    ]
    for k in (k for k in keys if k not in grid):
        cells = [_fmt(r[k]) if r.get(k) not in (None, "") else "" for r in rows]
        if k in stats and len(rows) > 1:
            m, lo, hi = stats[k]
            tail = [_fmt(m), f"[{_fmt(lo)}, {_fmt(hi)}]"]
        else:
            vals = [float(r[k]) for r in rows if isinstance(r.get(k), (int, float))]
            tail = [_fmt(sum(vals) / len(vals)) if vals else "", ""]
        md.append(f"| {k} | " + " | ".join(cells + tail) + " |")
    return "\n".join(md) + "\n"


def _trial_log(total: int, progress: bool | None):
    """A Tune callback that prints each trial's start, end (with its headline figures) or error,
    and counts the finished ones on a bar (:mod:`vl_gym.lab.progress`)."""
    from ray import tune

    from .progress import bar

    class TrialLog(tune.Callback):
        def __init__(self):
            self.done, self.shown = 0, None

        def __getstate__(self):  # Tune saves its callbacks with the experiment: the bar stays here
            return {"done": self.done, "shown": None}

        def _bar(self):
            if self.shown is None:
                self.shown = bar(total, "study", progress, unit="trial")
                self.shown.update(self.done)
            return self.shown

        @staticmethod
        def _name(trial) -> str:
            point = trial.config.get("spec", {}).get("point", {})
            return ", ".join(f"{k}={v}" for k, v in point.items()) or str(trial)

        def on_trial_start(self, iteration, trials, trial, **info):
            self._bar()
            print(f"trial {self._name(trial)}: started ({self.done}/{total} done)", flush=True)

        def on_trial_complete(self, iteration, trials, trial, **info):
            self.done += 1
            self._bar().update(1)
            r = trial.last_result or {}
            heads = [f"{k} {r[k]:.3f}" for k in ("suite/success", "random/success", "paper/success") if k in r]
            print(f"trial {self._name(trial)}: done ({self.done}/{total}) {', '.join(heads)}", flush=True)

        def on_trial_error(self, iteration, trials, trial, **info):
            self.done += 1
            self._bar().update(1)
            print(f"trial {self._name(trial)}: FAILED ({self.done}/{total})", flush=True)

        def on_experiment_end(self, trials, **info):
            if self.shown is not None:
                self.shown.close()

    return TrialLog()


def sweep(
    path: str | Path, address: str | None = None, runs_dir: str = "runs", resume: bool = False, progress=None
) -> Path:
    """Run the sweep on Ray Tune; return the path of ``results.csv``. With ``resume``, the study
    of the same name in ``runs_dir`` goes on: its finished trials are kept, its unfinished ones
    run again (a trial's training itself resuming from its run folder, see
    :func:`vl_gym.lab.train.train`). ``progress``: a bar of the trials (each is printed anyway)."""
    cfg = load_sweep(path)
    out = (Path(runs_dir) / cfg["name"]).resolve()
    specs = trial_configs(cfg, out)  # every trial's config checked before Ray starts
    experiment = out / "ray" / cfg["name"]
    if resume and not experiment.is_dir():
        raise config_error("--resume", f"no study to resume: {str(experiment)!r} does not exist")
    out.mkdir(parents=True, exist_ok=True)

    import ray
    from ray import tune

    if resume and not tune.Tuner.can_restore(str(experiment)):
        raise config_error("--resume", f"{str(experiment)!r} holds no Ray Tune experiment to restore")
    # A Ray session left by an earlier call would be reused whatever the address: start afresh.
    ray.shutdown()
    ray.init(address=address, include_dashboard=False, log_to_driver=False)

    def trainable(config):
        spec = config["spec"]
        if resume:  # the trial's own run folder, as an interrupted trial left it
            spec = {**spec, "resume": True}
        tune.report(run_trial(spec))

    resources = tune.with_resources(trainable, {"cpu": cfg["cpus_per_trial"]})
    if resume:
        tuner = tune.Tuner.restore(str(experiment), resources, resume_unfinished=True)
        print(f"resuming the study in {experiment}", flush=True)
    else:
        tuner = tune.Tuner(
            resources,
            param_space={"spec": tune.grid_search(specs)},
            run_config=tune.RunConfig(
                name=cfg["name"],
                storage_path=str(out / "ray"),
                verbose=0,
                callbacks=[_trial_log(len(specs), progress)],
            ),
        )
    try:
        results = tuner.fit()
    finally:
        ray.shutdown()
    rows = [r.metrics for r in results if r.metrics]
    errors = [str(r.error) for r in results if r.error]
    keys = sorted({k for r in rows for k in r if "/" in k or k in cfg["grid"] or k in ("env_steps_per_s", "wall_s")})
    table = out / "results.csv"
    with open(table, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys, extrasaction="ignore")
        w.writeheader()
        w.writerows(rows)
    (out / "results.md").write_text(results_markdown(cfg["name"], rows, list(cfg["grid"]), keys))
    print(f"{len(rows)} trials -> {table}")
    if errors:
        raise RuntimeError(f"{len(errors)} trial(s) failed: {errors[0][:500]}")
    return table
