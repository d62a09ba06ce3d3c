"""Two builds of `examples/vec_steps.rs` run alternately, medians and minima side by side.

    git worktree add ../base <commit>
    (cd ../base && cargo build --release --example vec_steps)
    cargo build --release --example vec_steps
    python benches/side_by_side.py ../base/target/release/examples/vec_steps \
        target/release/examples/vec_steps --threads 2 --sizes 16,64,1024,8192 --runs 8

On a noisy machine one run of each says little; alternating them and taking medians over
several runs is what the tables in benches/README.md report. Environment variables (PAPER,
FLUSH_KB) pass through to both binaries.
"""

from __future__ import annotations

import argparse
import re
import statistics
import subprocess


def main(argv: list[str] | None = None) -> dict[int, tuple[list[float], list[float]]]:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("before", help="vec_steps binary of the old build")
    p.add_argument("after", help="vec_steps binary of the new build")
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--sizes", default="64,1024,8192")
    p.add_argument("--runs", type=int, default=8, help="runs of each binary (alternating)")
    a = p.parse_args(argv)
    times: dict[str, dict[int, list[float]]] = {"before": {}, "after": {}}
    for r in range(a.runs):
        order = ("before", "after") if r % 2 == 0 else ("after", "before")
        for which in order:
            out = subprocess.run(
                [getattr(a, which), str(a.threads), a.sizes], capture_output=True, text=True, check=True
            ).stdout
            for m in re.finditer(r"B=\s*(\d+) threads=\d+: ([\d.]+) us", out):
                times[which].setdefault(int(m.group(1)), []).append(float(m.group(2)))
        print(f"run {r + 1}/{a.runs} done", flush=True)
    result = {}
    for b, before in times["before"].items():
        after = times["after"][b]
        mb, ma = statistics.median(before), statistics.median(after)
        print(
            f"B={b:5} threads={a.threads}: before {mb:.2f} (min {min(before):.2f}), after {ma:.2f} "
            f"(min {min(after):.2f}) us per env step; before/after {mb / ma:.2f}x (min {min(before) / min(after):.2f}x)"
        )
        result[b] = (before, after)
    return result


if __name__ == "__main__":
    main()
