"""The encoded network at C speed (issue 10, item 4): the frame path of `--bus virtual` inside
the C loop (`--bus codec`, pyfc.can.cloop.run_codec), with 1 % of the state frames lost.

* 5,000 s of example1 in process (the horizon that took 372 s on `--bus virtual` before);
* a day (86,400 s) of example1 and example2, `pyfc run SCENARIO --duration 86400 --record-every
  100 --bus codec --loss 0.01 --json` in a subprocess: its wall time (target for example1:
  <= 60 s) and its own peak resident memory (<= 200 MB), exit 0, bounded, every tick run.

    pytest tests/benchmarks/test_bench_codec_loop.py --benchmark-only
"""
import json
import shutil

import pytest

from pyfc import scenario
from pyfc.matrix import measure
from pyfc.can.cloop import run_codec
from pyfc.can.faults import Faults
from pyfc.can.node import LinkConfig

DAY = 86_400.0
RSS_LIMIT_MB = 200.0  # 10^6 bytes


def run_measured(argv: list[str]) -> tuple[int, str, float, float]:
    """(exit code, stdout (plus stderr on an error), max RSS in MB (10^6 bytes), wall s) of one child."""
    rc, out, err, rss, wall = measure(argv)
    return rc, out if rc in (0, 3) else out + err, rss, wall


@pytest.mark.parametrize("name", ["example1", "example2"])
def test_a_day_over_the_encoded_network(benchmark, name):
    argv = [shutil.which("pyfc"), "run", name, "--duration", str(DAY), "--record-every", "100", "--bus", "codec",
            "--loss", "0.01", "--json"]
    got = {}

    def once():
        got["rc"], got["out"], got["rss"], got["wall"] = run_measured(argv)

    benchmark.pedantic(once, rounds=1, iterations=1)
    benchmark.extra_info.update(max_rss_mb=got["rss"], wall_s=got["wall"])
    assert got["rc"] in (0, 3), got["out"]
    m = json.loads(got["out"])
    benchmark.extra_info.update(steps=m["steps"], bounded=m["bounded"],
                                tail=[a["tail_max_abs_error"] for a in m["agents"]])
    assert got["rc"] == 0 and m["bounded"] is True and m["steps"] == 8_640_000, m.get("failure")
    assert got["rss"] <= RSS_LIMIT_MB, got
    frames = m["bus"]["frames"]
    dropped = sum(a["tx"]["dropped"] for a in frames["agents"])
    assert 0.009 < dropped / (3 * m["steps"]) < 0.011
    assert sum(a["tx"]["out_of_range"] for a in frames["agents"]) == 0


# after the days: a child's ru_maxrss counts the parent's pages at fork, so the parent stays small
def test_codec_loop_example1_5000s_loss(benchmark):
    sc = scenario.load("example1")
    steps = int(round(5000.0 / sc.dt))
    benchmark.extra_info["ticks"] = steps
    r, stats = benchmark.pedantic(run_codec, args=(sc, steps, sc.dt, LinkConfig(), Faults(loss=0.01)),
                                  kwargs=dict(record_every=100), rounds=1, iterations=1)
    benchmark.extra_info["ticks_per_s"] = steps / benchmark.stats.stats.mean
    assert r.bounded and r.steps == steps
    dropped = sum(a["tx"]["dropped"] for a in stats["agents"])
    assert 0.008 < dropped / (3 * steps) < 0.012
    assert max(a["tail_max_abs_error"] for a in r.metrics()["agents"]) <= 1e-3
