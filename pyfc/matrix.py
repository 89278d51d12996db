"""The deployment matrix: every shipped scenario in every arithmetic and over every transport
a deployment uses, run for a horizon and checked against the bounds of issue 10
(docs/long-runs.md). `pyfc matrix` runs it; tests/test_matrix.py asserts it.

A cell runs the documented command in a child process,

    pyfc run SCENARIO --duration T --record-every 100 [--real float32] [--bus codec --loss 0.01] --json

so that what is checked is what a user types, and the child's wall time and peak memory are
its own.
"""
from __future__ import annotations

import dataclasses
import json
import os
import subprocess
import sys
import time

SCENARIOS = ("example1", "example2", "order4-ring")
REALS = ("float64", "float32")
TRANSPORTS = ("exact", "can")  # exact states, or CAN-encoded states with 1 % frame loss
TAIL_BOUND = {"example1": 1e-3, "example2": 1e-2, "order4-ring": 1e-2}  # max |y_i - y_r|, last 10 %
LOSS = 0.01
RECORD_EVERY = 100
DAY = 86_400.0


@dataclasses.dataclass(frozen=True)
class Cell:
    scenario: str
    real: str
    transport: str

    @property
    def name(self) -> str:
        return f"{self.scenario}/{self.real}/{self.transport}"

    def command(self, seconds: float) -> list[str]:
        cmd = [sys.executable, "-m", "pyfc.cli", "run", self.scenario, "--duration", f"{seconds:g}",
               "--record-every", str(RECORD_EVERY), "--json"]
        if self.real != "float64":
            cmd += ["--real", self.real]
        if self.transport == "can":
            cmd += ["--bus", "codec", "--loss", f"{LOSS:g}"]
        return cmd


def cells(scenarios=SCENARIOS, reals=REALS, transports=TRANSPORTS) -> list[Cell]:
    for name, allowed, values in (("scenario", SCENARIOS, scenarios), ("real", REALS, reals),
                                  ("transport", TRANSPORTS, transports)):
        bad = [v for v in values if v not in allowed]
        if bad:
            raise ValueError(f"{name} must be among {', '.join(allowed)}, got {', '.join(bad)}")
    return [Cell(s, r, t) for s in scenarios for r in reals for t in transports]


def measure(argv: list[str]) -> tuple[int, str, str, float, float]:
    """(exit code, stdout, stderr, the child's own peak RSS in MB (10^6 bytes), wall s) of one command,
    run from a neutral folder: a source checkout in the cwd would shadow the installed package."""
    import tempfile

    with tempfile.TemporaryDirectory(prefix="pyfc-measure-") as tmp, \
            open(os.path.join(tmp, "out"), "w+") as out, open(os.path.join(tmp, "err"), "w+") as err:
        t0 = time.monotonic()
        proc = subprocess.Popen(argv, stdout=out, stderr=err, cwd=tmp)
        _, status, usage = os.wait4(proc.pid, 0)  # this child's rusage alone
        wall = time.monotonic() - t0
        out.seek(0)
        err.seek(0)
        return os.waitstatus_to_exitcode(status), out.read(), err.read(), usage.ru_maxrss * 1024 / 1e6, wall


def run_cell(cell: Cell, seconds: float) -> dict:
    """The cell's JSON metrics plus exit status, wall time and the child's own peak RSS."""
    rc, text, errors, rss, wall = measure(cell.command(seconds))
    try:
        metrics = json.loads(text) if text.strip() else None
    except json.JSONDecodeError:
        metrics = None
    return {"cell": cell.name, "scenario": cell.scenario, "real": cell.real, "transport": cell.transport,
            "seconds": seconds, "exit": rc, "wall_s": wall, "max_rss_mb": rss,
            "metrics": metrics, "stderr": errors.strip()[-2000:]}


def problems(result: dict) -> list[str]:
    """What keeps a cell from passing (empty: it passes)."""
    out = []
    m = result["metrics"]
    if result["exit"] != 0:
        out.append(f"exit {result['exit']}: {result['stderr'][-300:]}")
    if m is None:
        return out + ["no JSON"]
    if not m.get("bounded"):
        out.append(f"not bounded: {m.get('failure')}")
    bound = TAIL_BOUND[result["scenario"]]
    for a in m.get("agents", []):
        tail = a.get("tail_max_abs_error")
        if tail is None or tail > bound:
            out.append(f"agent {a['id']}: tail {tail} > {bound:g}")
        if a.get("steady_jumps_per_s") is None:
            out.append(f"agent {a['id']}: no steady_jumps_per_s")
    return out


def drift_summary(m: dict) -> tuple[float | None, float | None]:
    """The largest |drift per 10^4 s| of any lambda and of any |theta| in a run."""
    lam, th = [], []
    for a in m.get("agents", []):
        d = a.get("drift_per_1e4_s") or {}
        lam += [abs(v) for v in d.get("lambda") or [] if v is not None]
        th += [abs(v) for v in d.get("theta_norm") or [] if v is not None]
    return (max(lam) if lam else None, max(th) if th else None)


def markdown(results: list[dict]) -> str:
    rows = ["| scenario | real | states | bounded | tail max \\|y − y_r\\| (worst agent) | bound | "
            "steady jumps/s (sum) | max drift per 10⁴ s: λ̂ / \\|θ̂\\| | wall | peak RSS |",
            "|---|---|---|---|---|---|---|---|---|---|"]
    for r in results:
        m = r["metrics"] or {}
        tails = [a["tail_max_abs_error"] for a in m.get("agents", []) if a.get("tail_max_abs_error") is not None]
        lam, th = drift_summary(m) if m else (None, None)
        states = "exact" if r["transport"] == "exact" else f"CAN, {LOSS:.0%} loss"
        rows.append("| {} | {} | {} | {} | {} | {:g} | {} | {} / {} | {:.1f} s | {} |".format(
            r["scenario"], r["real"], states, "yes" if m.get("bounded") else f"NO ({m.get('failure')})",
            f"{max(tails):.2e}" if tails else "–", TAIL_BOUND[r["scenario"]],
            f"{m['steady_jumps_per_s']:.1f}" if m.get("steady_jumps_per_s") is not None else "–",
            f"{lam:.2e}" if lam is not None else "–", f"{th:.2e}" if th is not None else "–",
            r["wall_s"], f"{r['max_rss_mb']:.0f} MB" if r["max_rss_mb"] else "–"))
    return "\n".join(rows)


def main(args) -> int:
    """`pyfc matrix`: run the cells, print a table (or --json), exit 3 if any cell fails."""
    chosen = cells(args.scenario or SCENARIOS, args.real or REALS, args.transport or TRANSPORTS)
    results = []
    for cell in chosen:
        r = run_cell(cell, args.duration)
        r["problems"] = problems(r)
        results.append(r)
        if not args.json:
            status = "ok" if not r["problems"] else "FAIL: " + "; ".join(r["problems"])
            print(f"{cell.name:<28} {r['wall_s']:7.1f} s  {status}", file=sys.stderr, flush=True)
    if args.json:
        from .cli import _dumps  # no NaN / Infinity tokens
        print(_dumps({"duration": args.duration, "cells": results}))
    else:
        print(markdown(results))
    return 0 if all(not r["problems"] for r in results) else 3
