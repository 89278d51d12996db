"""`pyfc bench` and the loops it times: the schema, and that the loops compute what they claim."""
import json
import math

import numpy as np

from pyfc import cli, numpy_loop, scenario
from pyfc.bench import RATIO_KEYS, SCALING_SIZES, ClosedLoopC
from pyfc.sim import simulate

# the numpy loop is the spec's closed forms in another order of operations: over the first
# 5 s of Example 1 it agrees with the C loop (exact derivatives) to rounding, far inside this
NUMPY_TOL = 1e-9


def _have_scipy():
    try:
        import scipy  # noqa: F401
    except ImportError:
        return False
    return True


def test_bench_json_quick(capsys):
    assert cli.main(["bench", "--json", "--quick"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert set(r) == {"machine", "ns_per_step", "ratios", "example1_s", "scaling"}
    assert isinstance(r["machine"], str) and r["machine"]
    assert set(r["ratios"]) == set(RATIO_KEYS)
    assert set(r["scaling"]) == {str(n) for n in SCALING_SIZES}
    numbers = dict(r["ns_per_step"], example1_s=r["example1_s"],
                   **{f"ratio {k}": v for k, v in r["ratios"].items()},
                   **{f"scaling {k}": v for k, v in r["scaling"].items()})
    if not _have_scipy():  # the one number that needs scipy
        assert numbers.pop("ratio closed_loop_c_vs_scipy") is None
    for k in ("step_cffi_n2", "step_c_loop_n2", "step_numpy_ref_n2", "step_c_loop_n3", "step_numpy_ref_n3",
              "floor_n2", "floor_n3", "closed_loop_c_tick"):
        assert k in r["ns_per_step"], k
    for k, v in numbers.items():
        assert isinstance(v, (int, float)) and not isinstance(v, bool), k
        assert math.isfinite(v) and v > 0, f"{k} = {v}"
    # a step costs at least its transcendental calls
    assert r["ratios"]["step_vs_floor_n2"] >= 1 and r["ratios"]["step_vs_floor_n3"] >= 1


def test_bare_c_loop_ends_where_simulate_ends():
    sc = scenario.load("example1")
    ticks = int(round(2.0 / sc.dt))
    c = ClosedLoopC(sc).run(ticks)
    assert c["ticks"] == ticks and c["failed"] == -1
    ref = simulate(sc, duration=2.0, loop="python")
    np.testing.assert_array_equal(c["x_final"], ref.x[-1])


def test_numpy_loop_tracks_the_c_loop():
    sc = scenario.load("example1")
    ticks = int(round(5.0 / sc.dt))
    for kind in ("hysteresis", "none"):
        s = sc.with_quantizer(kind)
        c = simulate(s, duration=5.0)
        m = numpy_loop.simulate(s, duration=5.0)
        assert np.max(np.abs(m["x"] - c.x)) <= NUMPY_TOL, kind
        assert np.max(np.abs(m["u"] - c.u)) <= NUMPY_TOL, kind
        assert np.max(np.abs(m["qu"] - c.qu)) <= NUMPY_TOL, kind
