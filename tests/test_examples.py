"""The paper's examples end to end: convergence with every quantizer, jump counts."""
import numpy as np
import pytest

from pyfc import scenario
from pyfc.sim import simulate

TAIL_BOUND = 0.02  # max |y_i - y_r| over the last 10 % of the horizon


@pytest.fixture(scope="module")
def runs():
    out = {}
    for name in ("example1", "example2"):
        sc = scenario.load(name)
        out[name] = {q: simulate(sc, quantizer=q).metrics() for q in ("hysteresis", "log", "none")}
    return out


@pytest.mark.parametrize("name", ["example1", "example2"])
@pytest.mark.parametrize("q", ["hysteresis", "log", "none"])
def test_example_converges(runs, name, q):
    m = runs[name][q]
    assert m["bounded"]
    assert m["steps"] == (50_000 if name == "example1" else 80_000)
    for a in m["agents"]:
        assert a["tail_max_abs_error"] <= TAIL_BOUND, (name, q, a)


@pytest.mark.parametrize("name", ["example1", "example2"])
def test_hysteresis_switches_less_than_log_and_than_unquantized(runs, name):
    r = runs[name]
    assert r["hysteresis"]["total_jumps"] < r["log"]["total_jumps"]
    assert r["hysteresis"]["total_jumps"] < r["none"]["total_jumps"]


def test_example1_log_switches_less_than_unquantized(runs):
    # Example 2 inverts this (docs/results.md): there the unquantized u settles to
    # changes below 1e-6 per sample while the log quantizer keeps toggling levels.
    assert runs["example1"]["log"]["total_jumps"] < runs["example1"]["none"]["total_jumps"]


def test_example2_as_printed_diverges_early():
    m = simulate(scenario.load("example2-as-printed"), duration=60.0).metrics()
    assert not m["bounded"]
    assert m["steps"] < 6000


def test_literal_root_on_example1_bursts_after_convergence():
    """Without the cap, phi grows as the errors vanish and the sampled loop bursts."""
    sc = scenario.load("example1")
    for c in sc.configs:
        c.phi_max = 0.0
    m = simulate(sc).metrics()
    assert max(a["max_abs_u"] for a in m["agents"]) > 100
    assert max(a["tail_max_abs_error"] for a in m["agents"]) > 0.05
