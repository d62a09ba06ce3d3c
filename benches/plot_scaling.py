"""Plots the scaling bench: control-period time against N, and per agent.

cargo bench --bench scaling -- --json benches/scaling.json
python benches/plot_scaling.py benches/scaling.json [--out benches/scaling.png]
"""

from __future__ import annotations

import argparse
import json

from vl_gym.lab.plots import pyplot


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("json", help="written by `cargo bench --bench scaling -- --json FILE`")
    p.add_argument("--out", default="benches/scaling.png")
    a = p.parse_args(argv)
    with open(a.json) as f:
        data = json.load(f)
    rows = data["by_n"]
    n = [r["n"] for r in rows]
    t = [r["period_us"] for r in rows]
    plt = pyplot()
    fig, (left, right) = plt.subplots(1, 2, figsize=(9, 3.6))
    left.plot(n, t, "o-", label="measured")
    left.plot(n, [t[0] * x / n[0] for x in n], "--", color="grey", label="linear from N = 9")
    left.set(xscale="log", yscale="log", xlabel="agents N (links of 5)", ylabel="control period (us)")
    left.legend(fontsize=8)
    right.plot(n, [1e3 * ti / ni for ti, ni in zip(t, n)], "o-")
    right.set(xscale="log", xlabel="agents N (links of 5)", ylabel="per agent (ns)", ylim=(0, None))
    fig.suptitle("one control period (fit, feedback, placeholders, u, Euler step)", fontsize=9)
    fig.tight_layout()
    fig.savefig(a.out, dpi=120)
    plt.close(fig)
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
