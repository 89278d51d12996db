"""A day in constant memory (issue 10, item 6): 86,400 s at dt = 0.01 s (8.64 million ticks),
`pyfc run SCENARIO --duration 86400 --record-every 100 --json` in a subprocess, whose own
peak resident memory (os.wait4's rusage of that child alone) must stay <= 200 MB.

Outside the default run (like every benchmark here):
    pytest tests/benchmarks/test_bench_long_run.py --benchmark-only
"""
import json
import os
import shutil
import sys
import time

import numpy as np
import pytest

from pyfc import scenario
from pyfc.matrix import measure
from pyfc.plants import is_c_plant
from pyfc.sim import simulate

DAY = 86_400.0
RSS_LIMIT_MB = 200.0  # 10^6 bytes
MAX_MINUTES = 10  # a scenario whose day would take longer is skipped (order4-ring took ~30 min on the
                  # n = 4 jets kernel; ~50 s on the closed form)


def run_measured(argv: list[str]) -> tuple[int, str, float, float]:
    """(exit code, stdout (plus stderr on an error), max RSS in MB (10^6 bytes), wall s) of one child."""
    rc, out, err, rss, wall = measure(argv)
    return rc, out if rc in (0, 3) else out + err, rss, wall


@pytest.mark.parametrize("name", ["example1", "example2", "order4-ring"])
def test_a_day_in_at_most_200_mb(benchmark, name):
    sc = scenario.load(name)
    if not is_c_plant(sc.plant):
        pytest.skip(f"{name}'s plant is evaluated in Python: a day would take hours")
    t0 = time.perf_counter()
    simulate(sc, duration=2000 * sc.dt)
    minutes = (time.perf_counter() - t0) / 2000 * (DAY / sc.dt) / 60
    if minutes > MAX_MINUTES:
        pytest.skip(f"a day of {name} would take ~{minutes:.0f} min here (> {MAX_MINUTES}); "
                    f"test_the_record_of_a_day_fits measures its memory")
    argv = [shutil.which("pyfc"), "run", name, "--duration", str(DAY), "--record-every", "100", "--json"]
    got = {}

    def once():
        got["rc"], got["out"], got["rss"], got["wall"] = run_measured(argv)

    benchmark.pedantic(once, rounds=1, iterations=1)
    benchmark.extra_info.update(max_rss_mb=got["rss"], wall_s=got["wall"])
    assert got["rc"] in (0, 3), got["out"]  # 3: the run stopped early (not bounded)
    m = json.loads(got["out"])
    benchmark.extra_info.update(steps=m["steps"], bounded=m["bounded"])
    assert got["rss"] <= RSS_LIMIT_MB, got
    # the rest of issue 10's contract: exit 0, bounded, the tail and the steady jump rate reported
    assert got["rc"] == 0 and m["bounded"] is True and m["steps"] == 8_640_000, m.get("failure")
    assert m["steady_jumps_per_s"] is not None and all(a["tail_max_abs_error"] is not None for a in m["agents"])


RECORD_ONLY = """
import resource, sys
import numpy as np
from pyfc import scenario
from pyfc.record import Recorder
from pyfc.sim import MAX_CHUNK_TICKS, rules_of

sc = scenario.load(sys.argv[1])
N, n, steps = sc.n_agents, sc.order, int(sys.argv[2])
rules = rules_of(sc.configs, n)
rec = Recorder(scenario=sc.name, quantizer="hysteresis", dt=0.01, steps=steps, x0=np.zeros((N, n)),
               yr_of=lambda t: np.zeros(len(t)), lam0=np.zeros((N, n)), theta0=np.zeros((N, n, rules.max())),
               rules=rules, record_every=100)
done = 0
while done < steps:
    count = min(MAX_CHUNK_TICKS, steps - done)
    buf = rec.next_chunk(count)
    for a in (buf.x, buf.u, buf.qu, buf.theta, buf.lam):
        a.fill(done * 1e-9)
    rec.commit(count)
    done += count
r = rec.finish(None)
assert r.x.shape[0] == steps // 100 + 1 and r.steps == steps
print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024 / 1e6)
"""


@pytest.mark.parametrize("name", ["example1", "example2", "order4-ring"])
def test_the_record_of_a_day_fits(benchmark, name):
    """The record alone (a day of ticks fed to the Recorder, no controller, no plant): what a
    day of the scenario costs whichever loop runs it, and whether or not it stays bounded.
    order4-ring (N = 6, n = 4, 120 theta entries per sample) is the largest shipped one."""
    got = {}

    def once():
        got["rc"], got["out"], got["rss"], got["wall"] = run_measured(
            [sys.executable, "-c", RECORD_ONLY, name, str(int(DAY / 0.01))])

    benchmark.pedantic(once, rounds=1, iterations=1)
    assert got["rc"] == 0, got["out"]
    benchmark.extra_info.update(max_rss_mb=got["rss"])
    assert np.isclose(float(got["out"]), got["rss"], rtol=0.05)  # the child's own view agrees
    assert got["rss"] <= RSS_LIMIT_MB, got
