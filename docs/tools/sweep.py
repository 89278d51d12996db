"""Reproduce the tables of docs/regularisation.md and docs/example2.md.

    python docs/tools/sweep.py                 # every variant of both tables
    python docs/tools/sweep.py example2 "root_mode='smooth', root_eps=0.03"
    python docs/tools/sweep.py example1 "q='hysteresis', quantizer_reading='literal'"

Each variant overrides [controller] keys of a shipped scenario (q= picks the
quantizer) and prints tail max |y - y_r| per agent, max |u|, jumps, and when
the run stopped early, why.
"""
from __future__ import annotations

import copy
import sys
import tomllib
from importlib import resources

from pyfc import scenario
from pyfc.sim import simulate

TABLES = {
    "example1": ["root_mode='exact', phi_max=0.0", "root_mode='smooth', root_eps=1e-3, phi_max=0.0",
                 "root_mode='exact', phi_max=10.0"],
    "example2": ["root_mode='exact', phi_max=0.0", "root_mode='smooth', root_eps=1e-3, phi_max=0.0",
                 "root_mode='smooth', root_eps=1e-2, phi_max=0.0", "root_mode='smooth', root_eps=3e-2, phi_max=0.0",
                 "root_mode='smooth', root_eps=0.1, phi_max=0.0", "root_mode='exact', phi_max=30.0",
                 "root_mode='exact', phi_max=10.0", "root_mode='exact', phi_max=5.0"],
}


def run(name: str, spec: str) -> str:
    overrides = eval(f"dict({spec})", {"__builtins__": {"dict": dict}})  # noqa: S307 - a developer tool
    quantizers = [overrides.pop("q")] if "q" in overrides else ["hysteresis", "log", "none"]
    data = tomllib.loads((resources.files("pyfc.scenarios") / f"{name}.toml").read_text())
    for key, value in overrides.items():  # quantizer_<key> goes to [quantizer], the rest to [controller]
        if key.startswith("quantizer_"):
            data["quantizer"][key[len("quantizer_"):]] = value
        else:
            data["controller"][key] = value
    sc = scenario.parse(copy.deepcopy(data), f"{name} + {spec}")
    lines = []
    for q in quantizers:
        r = simulate(sc, quantizer=q)
        m = r.metrics()
        tail = " / ".join(f"{a['tail_max_abs_error']:.2g}" for a in m["agents"])
        umax = " / ".join(f"{a['max_abs_u']:.3g}" for a in m["agents"])
        jumps = " / ".join(str(a["jumps"]) for a in m["agents"])
        end = f"stopped at {r.steps * r.dt:.1f} s: {r.failure}" if r.failure else "bounded"
        lines.append(f"| {name} | {spec} | {q} | {tail} | {umax} | {jumps} | {end} |")
    return "\n".join(lines)


def main(argv: list[str]) -> None:
    print("| scenario | variant | quantizer | tail | max abs u | jumps | end |")
    print("|---|---|---|---|---|---|---|")
    todo = [(argv[0], s) for s in argv[1:]] if argv else [(n, s) for n, specs in TABLES.items() for s in specs]
    for name, spec in todo:
        print(run(name, spec), flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
