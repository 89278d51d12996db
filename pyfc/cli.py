"""The ``pyfc`` command: run scenarios, compare quantizers."""
from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from . import scenario as scenario_mod
from .sim import Progress, Result, simulate

QUANTIZERS = ("hysteresis", "log", "none")


def _positive(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not (v > 0) or v == float("inf"):
        raise argparse.ArgumentTypeError(f"must be a finite number > 0, got {text}")
    return v


def _table(m: dict) -> str:
    lines = [f"scenario {m['scenario']}  quantizer {m['quantizer']}  dt {m['dt']}  steps {m['steps']}"
             f"  bounded {'yes' if m['bounded'] else 'NO'}",
             f"{'agent':>5} {'final |y-yr|':>13} {'tail max |y-yr|':>16} {'jumps':>8} {'max |u|':>12}"]
    for a in m["agents"]:
        lines.append(f"{a['id']:>5} {a['final_abs_error']:>13.4e} {a['tail_max_abs_error']:>16.4e} "
                     f"{a['jumps']:>8d} {a['max_abs_u']:>12.4g}")
    lines.append(f"{'total':>5} {'':>13} {'':>16} {m['total_jumps']:>8d}")
    return "\n".join(lines)


def _save(result: Result, path: str) -> None:
    np.savez_compressed(path, t=result.t, x=result.x, u=result.u, qu=result.qu, theta=result.theta,
                        lam=result.lam, yr=result.yr)


def _run_one(sc, args, quantizer=None) -> Result:
    steps = int(round((args.duration or sc.duration) / (args.dt or sc.dt)))
    bar = Progress(steps)
    try:
        return simulate(sc, quantizer=quantizer, duration=args.duration, dt=args.dt, progress=bar)
    finally:
        bar.close()


def cmd_run(args) -> int:
    sc = scenario_mod.load(args.scenario)
    result = _run_one(sc, args, args.quantizer)
    m = result.metrics()
    if result.failure:
        m["failure"] = result.failure
    if args.out:
        _save(result, args.out)
    if args.plot:
        from .plot import plot_run
        plot_run(result, args.plot)
    print(json.dumps(m) if args.json else _table(m) + (f"\nstopped early: {result.failure}" if result.failure else ""))
    return 0 if result.bounded else 3


def cmd_compare(args) -> int:
    sc = scenario_mod.load(args.scenario)
    rows, results = {}, {}
    for q in QUANTIZERS:
        results[q] = _run_one(sc, args, q)
        rows[q] = results[q].metrics()
    if args.plot:
        from .plot import plot_compare
        plot_compare(results, args.plot)
    if args.json:
        print(json.dumps({"scenario": sc.name, "runs": rows, "paper": sc.paper}))
        return 0
    N = sc.n_agents
    print(f"scenario {sc.name}: jump counts of the transmitted control (|s_k - s_(k-1)| > 1e-6)")
    print(f"{'method':<11} {'agent':>5} {'pyfc':>8} {'paper':>8} {'tail max |y-yr|':>16} {'bounded':>8}")
    for q in QUANTIZERS:
        m, paper = rows[q], sc.paper.get(q)
        for i in range(N):
            a = m["agents"][i]
            pv = f"{paper[i]:d}" if paper else "-"
            print(f"{q if i == 0 else '':<11} {a['id']:>5} {a['jumps']:>8d} {pv:>8} {a['tail_max_abs_error']:>16.4e} "
                  f"{('yes' if m['bounded'] else 'NO') if i == 0 else '':>8}")
        ptot = f"{sum(paper):d}" if paper else "-"
        print(f"{'':<11} {'total':>5} {m['total_jumps']:>8d} {ptot:>8}")
    return 0 if all(r["bounded"] for r in rows.values()) else 3


def cmd_scenarios(args) -> int:
    for name in scenario_mod.shipped():
        sc = scenario_mod.load(name)
        print(f"{name:<22} n={sc.order} N={sc.n_agents}  {sc.description}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="pyfc", description="Adaptive fuzzy consensus control with quantized inputs.")
    sub = p.add_subparsers(dest="command", required=True)

    def common(sp):
        sp.add_argument("scenario", help="a shipped scenario name (see `pyfc scenarios`) or a TOML file")
        sp.add_argument("--duration", type=_positive, help="simulated seconds (default: the scenario's)")
        sp.add_argument("--dt", type=_positive, help="control period in seconds (default: the scenario's)")
        sp.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
        sp.add_argument("--plot", metavar="DIR", help="write PNG figures into DIR (needs pyfc[plot])")

    r = sub.add_parser("run", help="simulate one scenario and print per-agent metrics")
    common(r)
    r.add_argument("--quantizer", choices=QUANTIZERS, help="override the scenario's quantizer")
    r.add_argument("--out", metavar="FILE.npz", help="write t, x, u, qu, theta, lam, yr")
    r.set_defaults(func=cmd_run)
    c = sub.add_parser("compare", help="run all three quantizers; the paper's Table 1/2 beside ours")
    common(c)
    c.set_defaults(func=cmd_compare)
    s = sub.add_parser("scenarios", help="list the shipped scenarios")
    s.set_defaults(func=cmd_scenarios)
    return p


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except scenario_mod.ScenarioError as exc:
        print(f"pyfc: error: {exc}", file=sys.stderr)
        return 2
    except (ValueError, TypeError) as exc:
        print(f"pyfc: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"pyfc: error: {exc}", file=sys.stderr)
        return 2
    except ImportError as exc:
        print(f"pyfc: error: {exc} (install the plot extra: pip install 'pyfc[plot]')", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
