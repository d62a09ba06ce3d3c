"""An attack on the env's config: every key and list element that ``configs/envs/default.toml``
lists, at every depth, set in turn to each of a set of hostile values, built as a
``GalleryVectorEnv(2)``, reset and stepped three times with random actions. Each case runs in
a child process under a 4 GB address-space cap and a 20 s limit (a crash or a hang costs one
case, and the child is restarted). Prints the count of each outcome and a few cases of each
class that is a defect.

    .venv/bin/python benches/attack.py [--json FILE]
"""

from __future__ import annotations

import argparse
import collections
import copy
import json
import selectors
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
VALUES = [-1, 0, 0.5, 1e308, -1e308, 2**64, "x", [], {}, True, None, [1e308, 1e308], "nan"]
LIMIT_S, CAP = 20.0, 4 * 2**30

CHILD = r"""
import json, math, resource, sys
import numpy as np
resource.setrlimit(resource.RLIMIT_AS, ({cap}, {cap}))
import vl_gym
for line in sys.stdin:
    case = json.loads(line)
    try:
        env = vl_gym.GalleryVectorEnv(2, config=case["config"])
        obs, _ = env.reset(seed=0)
        env.action_space.seed(0)
        finite = bool(np.isfinite(obs).all())
        for _ in range(3):
            obs, rew, *_ = env.step(env.action_space.sample())
            finite = finite and bool(np.isfinite(obs).all() and np.isfinite(rew).all())
        out = {{"class": "accepted, finite" if finite else "accepted, non-finite output"}}
    except vl_gym.ConfigError as e:
        k, key = case["key"], e.key
        named = key == k or key.startswith((k + ".", k + "["))
        within = k.startswith((key + "[", key + "."))
        cls = "the key" if named else "a table or list holding it" if within else "another key"
        out = {{"class": "refused naming " + cls, "error": str(e)[:200]}}
    except Exception as e:
        out = {{"class": "raw " + type(e).__name__, "error": str(e)[:200]}}
    print(json.dumps(out), flush=True)
"""


def paths(value, path=()):
    items = value.items() if isinstance(value, dict) else enumerate(value) if isinstance(value, list) else ()
    for k, v in items:
        yield (*path, k)
        yield from paths(v, (*path, k))


def dotted(path) -> str:
    return "".join(f"[{k}]" if isinstance(k, int) else f".{k}" for k in path).lstrip(".")


def cases(base: dict):
    for path in paths(base):
        for value in VALUES:
            cfg = copy.deepcopy(base)
            table = cfg
            for k in path[:-1]:
                table = table[k]
            table[path[-1]] = float("nan") if value == "nan" else value
            yield dotted(path), value, cfg


class Child:
    """A child process that runs cases one by one; restarted after a crash or a hang."""

    def __init__(self):
        self.proc = subprocess.Popen(
            [sys.executable, "-c", CHILD.format(cap=CAP)],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            text=True,
            cwd=ROOT,
        )
        self.sel = selectors.DefaultSelector()
        self.sel.register(self.proc.stdout, selectors.EVENT_READ)

    def run(self, key: str, cfg: dict) -> dict:
        # Python's json writes and reads NaN, so a NaN reaches the env as a float.
        self.proc.stdin.write(json.dumps({"key": key, "config": cfg}) + "\n")
        self.proc.stdin.flush()
        if not self.sel.select(timeout=LIMIT_S):
            self.proc.kill()
            return {"class": "hang (over 20 s)"}
        line = self.proc.stdout.readline()
        if not line:
            self.proc.wait()
            return {"class": f"crash (exit {self.proc.returncode})"}
        return json.loads(line)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", help="write every case and its outcome here")
    args = ap.parse_args()
    sys.path.insert(0, str(ROOT))
    from vl_gym.config import read_config_file

    base = read_config_file(ROOT / "configs" / "envs" / "default.toml")
    child, results = Child(), []
    for key, value, cfg in cases(base):
        out = child.run(key, cfg)
        if out["class"].startswith(("crash", "hang")):
            child = Child()
        results.append({"key": key, "value": repr(value), **out})
    counts = collections.Counter(r["class"] for r in results)
    print(f"{len(results)} cases over {len({r['key'] for r in results})} keys")
    for cls, n in counts.most_common():
        print(f"  {n:5d}  {cls}")
    for cls in counts:
        if cls.startswith(("refused naming the key", "accepted, finite")):
            continue
        for r in [r for r in results if r["class"] == cls][:5]:
            print(f"  {cls}: {r['key']} = {r['value']}: {r.get('error', '')}")
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=1))


if __name__ == "__main__":
    main()
