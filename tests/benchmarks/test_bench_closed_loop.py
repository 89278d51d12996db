"""Example 1's closed loop: the bare C loop (_sim.c), pyfc.sim.simulate (that loop, recorded), simulate
driven from Python tick by tick, pure numpy, and scipy on the continuous loop.

Every benchmark simulates DURATION seconds (TICKS control periods of 0.01 s).
"""
import numpy as np
import pytest

from pyfc import numpy_loop
from pyfc._core import lib
from pyfc.bench import ClosedLoopC, ring_scenario
from pyfc.sim import simulate

DURATION = 5.0


def test_closed_loop_c(benchmark, example1):
    loop = ClosedLoopC(example1)
    ticks = int(round(DURATION / example1.dt))
    table = loop.reference_table(ticks)
    benchmark.extra_info["ticks"] = ticks
    r = benchmark(loop.run, ticks, table)
    assert r["status"] == lib.FC_OK and r["ticks"] == ticks


@pytest.mark.parametrize("loop", ["c", "python"])
def test_closed_loop_simulate(benchmark, example1, loop):
    benchmark.extra_info["ticks"] = int(round(DURATION / example1.dt))
    r = benchmark.pedantic(simulate, args=(example1,), kwargs=dict(duration=DURATION, loop=loop), rounds=3,
                           iterations=1)
    assert r.bounded


def test_closed_loop_numpy(benchmark, example1):
    benchmark.extra_info["ticks"] = int(round(DURATION / example1.dt))
    r = benchmark.pedantic(numpy_loop.simulate, args=(example1,), kwargs=dict(duration=DURATION), rounds=2,
                           iterations=1)
    assert np.all(np.isfinite(r["x"]))


def test_closed_loop_scipy_continuous(benchmark, example1):
    pytest.importorskip("scipy")
    from pyfc.bench import scipy_continuous

    res = benchmark.pedantic(scipy_continuous, args=(example1, DURATION), rounds=2, iterations=1,
                             warmup_rounds=1)
    benchmark.extra_info["rhs_evaluations"] = int(res.nfev)
    assert res.success


@pytest.mark.parametrize("N", [3, 64, 256])
def test_ring_scaling(benchmark, N):
    loop = ClosedLoopC(ring_scenario(N))
    ticks = max(20, 20000 // N)
    table = loop.reference_table(ticks)
    benchmark.extra_info["agent_steps_per_round"] = N * ticks
    r = benchmark(loop.run, ticks, table)
    assert r["status"] == lib.FC_OK
