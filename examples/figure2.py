"""Figure 2 of the paper: Example 1's outputs y_i (i = 1, 2, 3) and the leader's y_r = 2.

    python examples/figure2.py [--duration SECONDS] [--quantizer KIND] [--out figure2.png] [--json]

loads the shipped scenario example1, simulates it through pyfc's Python API, prints
its metrics (the dict `pyfc run example1 --json` prints, without "real" and "bus") and,
where matplotlib is installed, writes the figure as a PNG.
"""
from __future__ import annotations

import argparse
import json
import sys

import pyfc


def figure(result: pyfc.Result, path: str) -> bool:
    """y_i(t) and y_r(t) as a PNG at path; False (and nothing written) without matplotlib."""
    try:
        import matplotlib
    except ImportError:
        return False
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4), constrained_layout=True)
    ax.plot(result.t, result.yr, "k--", lw=1.5, label="$y_r$")
    for i in range(result.x.shape[1]):
        ax.plot(result.t, result.x[:, i, 0], lw=1, label=f"$y_{i + 1}$")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("output")
    ax.set_title(f"Example 1: outputs and reference ({result.quantizer} quantizer)")
    ax.legend(loc="lower right")
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return True


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=None, help="seconds (default: the scenario's, 500)")
    ap.add_argument("--quantizer", choices=("hysteresis", "log", "none"), default=None,
                    help="default: the scenario's, hysteresis")
    ap.add_argument("--out", default="figure2.png", help="the PNG (default: figure2.png)")
    ap.add_argument("--json", action="store_true", help="print the metrics as one JSON object")
    args = ap.parse_args(argv)

    sc = pyfc.load_scenario("example1")
    result = pyfc.simulate(sc, duration=args.duration, quantizer=args.quantizer)
    m = result.metrics()
    if args.json:
        print(json.dumps(m))
    else:
        for a in m["agents"]:
            print(f"agent {a['id']}: final |y - y_r| {a['final_abs_error']:.3g}, "
                  f"tail max {a['tail_max_abs_error']:.3g}, jumps {a['jumps']}")
    if figure(result, args.out):
        print(f"wrote {args.out}", file=sys.stderr)
    else:
        print("matplotlib is not installed: no figure (pip install 'pyfc[plot]')", file=sys.stderr)
    return 0 if result.bounded else 3


if __name__ == "__main__":
    sys.exit(main())
