"""pyfc.record: the streamed metrics and the decimated record of a run.

The metrics are checked against a direct numpy computation from the full arrays of the
same run (record_every = 1), and against signals whose metrics are known by hand; a
run recorded with record_every K must keep exactly the K = 1 arrays[::K] plus the last
row, with the same metrics, whichever loop made the ticks."""
import dataclasses
import json
import tracemalloc

import numpy as np
import pytest

from pyfc import scenario
from pyfc.can.faults import Faults
from pyfc.can.inprocess import run_virtual
from pyfc.can.node import LinkConfig
from pyfc.record import Recorder, check_record_every
from pyfc.reference_signal import Reference
from pyfc.sim import simulate


def moving(name):
    """A scenario with a sinusoidal reference, so that y_r differs at every tick."""
    sc = scenario.load(name)
    return dataclasses.replace(sc, reference=Reference(offset=2.0, amplitude=0.5, omega=0.3, phase=0.1))


def expected_metrics(r, tail_from=None, half=None, fit_every=1):
    """The metrics of a K = 1 Result computed directly from its full arrays; the drift's line is
    fitted to every tick from `half` on, or to the ticks on a grid of fit_every and the last (the
    record of a run that stopped early)."""
    d, dt = r.steps, r.dt
    tail_from = int(np.floor(0.9 * d)) if tail_from is None else tail_from
    half = d // 2 if half is None else half
    err = np.abs(r.x[:, :, 0] - r.yr[:, None])
    s = r.u if r.quantizer == "none" else r.qu
    jump = np.abs(np.diff(s, axis=0)) > 1e-6  # jump[k - 1]: the change at tick k
    tail_jumps = np.count_nonzero(jump[max(tail_from - 1, 0):], axis=0)
    span = (d - tail_from) * dt
    th = np.linalg.norm(r.theta, axis=-1)
    fit = np.arange(half, d + 1)
    if fit_every > 1:
        fit = np.append(fit[(fit % fit_every == 0) & (fit < d)], d)
    return {
        "final": err[-1], "tail": err[tail_from:].max(axis=0), "jumps": np.count_nonzero(jump, axis=0),
        "max_u": np.abs(r.u).max(axis=0), "steady": tail_jumps / span, "steady_total": tail_jumps.sum() / span,
        "window": [tail_from * dt, d * dt], "drift_window": [half * dt, d * dt],
        "lam_drift": _ls_slope(fit * dt, r.lam[fit]) * 1e4,
        "theta_drift": _ls_slope(fit * dt, th[fit]) * 1e4,
    }


def _ls_slope(t, v):
    """The least-squares line's slope through (t, v[:, ...]), series by series (numpy's polyfit)."""
    flat = v.reshape(len(t), -1)
    return np.array([np.polyfit(t, flat[:, j], 1)[0] for j in range(flat.shape[1])]).reshape(v.shape[1:])


def assert_metrics(m, e, rules):
    assert [a["final_abs_error"] for a in m["agents"]] == list(e["final"])
    assert [a["tail_max_abs_error"] for a in m["agents"]] == list(e["tail"])
    assert [a["jumps"] for a in m["agents"]] == list(e["jumps"])
    assert m["total_jumps"] == e["jumps"].sum()
    assert [a["max_abs_u"] for a in m["agents"]] == list(e["max_u"])
    np.testing.assert_allclose([a["steady_jumps_per_s"] for a in m["agents"]], e["steady"], rtol=1e-12)
    assert m["steady_jumps_per_s"] == pytest.approx(e["steady_total"], rel=1e-12)
    np.testing.assert_allclose(m["tail_window_s"], e["window"], rtol=1e-12)
    np.testing.assert_allclose(m["drift_window_s"], e["drift_window"], rtol=1e-12)
    for i, a in enumerate(m["agents"]):
        d = a["drift_per_1e4_s"]
        np.testing.assert_allclose(d["lambda"], e["lam_drift"][i], rtol=1e-6, atol=1e-9)
        for q, v in enumerate(d["theta_norm"]):
            if rules[i][q] == 0:
                assert v is None
            else:
                assert v == pytest.approx(e["theta_drift"][i, q], rel=1e-6, abs=1e-9)


RULES = {"example1": [[0, 5]] * 3, "example2": [[0, 0, 5]] * 3, "order4-ring": [[0, 0, 0, 5]] * 6}


@pytest.mark.parametrize("name, seconds, quantizer, loop", [
    ("example1", 30.0, None, "c"), ("example1", 10.0, "none", "c"), ("example2", 20.0, "log", "c"),
    ("example1", 5.0, None, "python"), ("order4-ring", 2.0, None, "auto")])
def test_metrics_over_every_tick_equal_a_direct_computation(name, seconds, quantizer, loop):
    sc = moving(name)
    r = simulate(sc, quantizer, duration=seconds, loop=loop)
    assert r.failure is None and r.record_every == 1 and len(r.t) == r.steps + 1
    np.testing.assert_allclose(r.yr, sc.reference.value(r.t), rtol=1e-15)
    e = expected_metrics(r)
    assert e["jumps"].sum() > 0 and np.all(np.isfinite(e["lam_drift"]))
    assert_metrics(r.metrics(), e, RULES[name])


def decimated(a, K):
    """The rows K = 1 keeps at ticks 0, K, 2K, ... and its last row."""
    return a[::K] if (len(a) - 1) % K == 0 else np.concatenate([a[::K], a[-1:]])


def assert_decimated(full, part, K):
    assert part.record_every == K and part.steps == full.steps and part.failure == full.failure
    for field in ("t", "x", "u", "qu", "theta", "lam", "yr"):
        np.testing.assert_array_equal(getattr(part, field), decimated(getattr(full, field), K), err_msg=field)
    np.testing.assert_array_equal(part.t_u, decimated(full.t[:-1], K))
    np.testing.assert_array_equal(part.t[-1], full.t[-1])


# 700 ticks: the last state on the grid of 7; 701: the last state off it, the last control on it
@pytest.mark.parametrize("ticks", [700, 701, 703])
@pytest.mark.parametrize("loop", ["c", "python"])
def test_record_every_k_keeps_every_kth_row_and_the_metrics(ticks, loop):
    sc = moving("example1")
    full = simulate(sc, duration=ticks * sc.dt, loop=loop)
    for K in (7, 100, ticks + 5):
        part = simulate(sc, duration=ticks * sc.dt, loop=loop, record_every=K)
        assert_decimated(full, part, K)
        assert part.metrics() == full.metrics()
    assert len(simulate(sc, duration=ticks * sc.dt, loop=loop, record_every=ticks + 5).t) == 2  # first, last


def test_a_long_run_in_many_chunks_keeps_the_metrics():
    # 10,000 ticks go in chunks of 50 (CHUNKS): the K-grid and the tail window cross chunks
    for sc, rules in ((moving("example1"), RULES["example1"]), (scenario.load("example2"), RULES["example2"])):
        full = simulate(sc, duration=100.0)
        part = simulate(sc, duration=100.0, record_every=97)
        assert full.failure is None
        assert_decimated(full, part, 97)
        assert part.metrics() == full.metrics()
        assert_metrics(full.metrics(), expected_metrics(full), rules)


def test_the_virtual_bus_streams_into_the_same_record():
    sc = scenario.load("example1")
    f = Faults(loss=0.05, seed=2)
    full, _ = run_virtual(sc, 250, sc.dt, LinkConfig(), f)
    part, _ = run_virtual(sc, 250, sc.dt, LinkConfig(), f, record_every=7)
    assert full.failure is None and full.steps == 250
    assert_decimated(full, part, 7)
    assert part.metrics() == full.metrics()
    assert_metrics(full.metrics(), expected_metrics(full), RULES["example1"])
    # the estimates are the agents' own, read in process: they start where simulate's do and move
    direct = simulate(sc, duration=250 * sc.dt)
    np.testing.assert_array_equal(full.lam[0], direct.lam[0])
    np.testing.assert_array_equal(full.theta[0], direct.theta[0])
    assert np.any(full.theta[-1] != full.theta[0])


def test_a_failed_run_has_todays_metrics_with_k1_and_the_record_grid_with_k():
    # the literal design as printed diverges (docs/example2.md): stops at t = 22.7 s
    sc = scenario.load("example2-as-printed")
    full = simulate(sc, duration=40.0)
    d = full.steps
    assert full.failure is not None and 0 < d < full.planned_steps
    m = full.metrics()
    assert m["bounded"] is False
    assert_metrics(m, expected_metrics(full), RULES["example2"])  # tail from floor(0.9 d), middle d // 2
    for K in (7, 50):
        part = simulate(sc, duration=40.0, record_every=K)
        assert_decimated(full, part, K)
        w, h = int(np.floor(0.9 * d)) // K * K, d // 2 // K * K
        assert w < int(np.floor(0.9 * d))  # the grid moved the window here
        assert_metrics(part.metrics(), expected_metrics(full, tail_from=w, half=h, fit_every=K), RULES["example2"])


def feed(rec, arrays, sizes):
    """Hand arrays to rec in chunks of the given sizes (cycled)."""
    k, j = 0, 0
    n = len(arrays[0])
    while k < n:
        c = min(sizes[j % len(sizes)], n - k)
        rec.add(*(a[k: k + c] for a in arrays))
        k, j = k + c, j + 1


def known_signal(steps=1000, N=2):
    """s_k = floor(k / 4) mod 2 (agent 2: twice the amplitude): a jump at every k divisible
    by 4; |y - y_r| = 1 / (r + 1) at row r; lambda and theta grow linearly in t."""
    k = np.arange(steps)
    s = ((k // 4) % 2).astype(float)[:, None] * np.arange(1, N + 1)[None, :]
    r = np.arange(1, steps + 1)
    x = np.empty((steps, N, 2))
    x[:, :, 0] = (1.0 + 1.0 / (r + 1))[:, None]
    x[:, :, 1] = 0.0
    t = r * 0.01
    lam = np.stack([np.stack([0.2 + 0.5 * t, 0.1 + 2.0 * t], axis=-1)] * N, axis=1)
    theta = np.zeros((steps, N, 2, 2))
    theta[:, :, 1, 0] = (3.0 * t)[:, None]
    theta[:, :, 1, 1] = (4.0 * t)[:, None]  # |theta_2| = 5 t
    return x, s, s, theta, lam


def known_recorder(steps, K, N=2):
    return Recorder(scenario="known", quantizer="hysteresis", dt=0.01, steps=steps, x0=np.array([[2.0, 0.0]] * N),
                    yr_of=lambda ticks: np.ones(len(ticks)), lam0=np.array([[0.2, 0.1]] * N),
                    theta0=np.zeros((N, 2, 2)), rules=[[0, 2]] * N, record_every=K)


@pytest.mark.parametrize("K", [1, 7, 64])
@pytest.mark.parametrize("sizes", [[1000], [1], [13, 250, 3]])
def test_metrics_of_a_signal_known_by_hand(K, sizes):
    rec = known_recorder(1000, K)
    feed(rec, known_signal(), sizes)
    m = rec.finish(None).metrics()
    for a in m["agents"]:
        assert a["jumps"] == 249  # k = 4, 8, ..., 996
        # the tail window is ticks 900..1000 (1 s): jumps at k = 900, 904, ..., 996
        assert a["steady_jumps_per_s"] == pytest.approx(25.0, rel=1e-12)
        assert a["final_abs_error"] == pytest.approx(1 / 1001, rel=1e-12)
        assert a["tail_max_abs_error"] == pytest.approx(1 / 901, rel=1e-12)
        assert a["max_abs_u"] == a["id"]
        d = a["drift_per_1e4_s"]
        assert d["lambda"] == pytest.approx([0.5e4, 2.0e4], rel=1e-9)
        assert d["theta_norm"][0] is None and d["theta_norm"][1] == pytest.approx(5.0e4, rel=1e-9)
    assert m["steady_jumps_per_s"] == pytest.approx(50.0, rel=1e-12)
    assert m["tail_window_s"] == pytest.approx([9.0, 10.0]) and m["drift_window_s"] == pytest.approx([5.0, 10.0])
    assert m["total_jumps"] == 498 and m["bounded"] is True


@pytest.mark.parametrize("K", [1, 10])
def test_a_run_stopped_early_uses_the_ticks_it_completed(K):
    rec = known_recorder(1000, K)
    x, u, qu, theta, lam = known_signal()
    feed(rec, (x[:537], u[:537], qu[:537], theta[:537], lam[:537]), [100])
    r = rec.finish("stopped")
    m = r.metrics()
    assert r.steps == 537 and r.planned_steps == 1000 and m["steps"] == 537 and m["bounded"] is False
    w = int(np.floor(0.9 * 537)) // K * K  # 483, or 480 on the grid of 10
    h = 537 // 2 // K * K  # 268, or 260
    n_jumps = len(range(max(4, -(-w // 4) * 4), 537, 4))  # k >= w divisible by 4
    for a in m["agents"]:
        assert a["jumps"] == len(range(4, 537, 4))
        assert a["final_abs_error"] == pytest.approx(1 / 538, rel=1e-12)
        assert a["tail_max_abs_error"] == pytest.approx(1 / (w + 1), rel=1e-12)
        assert a["steady_jumps_per_s"] == pytest.approx(n_jumps / ((537 - w) * 0.01), rel=1e-12)
        assert a["drift_per_1e4_s"]["lambda"] == pytest.approx([0.5e4, 2.0e4], rel=1e-9)
    assert m["tail_window_s"] == pytest.approx([w * 0.01, 5.37])
    assert m["drift_window_s"] == pytest.approx([h * 0.01, 5.37])
    assert len(r.t) == len(range(0, 538, K)) + (537 % K != 0) and r.t[-1] == pytest.approx(5.37)


def test_a_run_that_fails_at_its_first_tick():
    r = known_recorder(100, 7).finish("stopped at once")
    m = r.metrics()
    assert r.steps == 0 and r.x.shape == (1, 2, 2) and r.u.shape == (0, 2)
    a = m["agents"][0]
    assert a["jumps"] == 0 and a["max_abs_u"] == 0.0 and a["final_abs_error"] == 1.0 and a["tail_max_abs_error"] == 1.0
    assert a["steady_jumps_per_s"] is None and a["drift_per_1e4_s"] is None and m["steady_jumps_per_s"] is None
    assert m["drift_window_s"] is None
    json.dumps(m, allow_nan=False)


def test_undefined_metrics_are_null_not_nan():
    rec = known_recorder(10, 1)
    x, u, qu, theta, lam = (a[:10].copy() for a in known_signal(10))
    u[3, 0] = np.nan
    rec.add(x, u, qu, theta, lam)
    m = rec.finish(None).metrics()
    assert m["agents"][0]["max_abs_u"] is None and m["agents"][1]["max_abs_u"] == 2.0
    json.dumps(m, allow_nan=False)  # raises on a NaN or an Infinity


def test_without_estimates_lam_and_theta_are_zero_and_drift_is_null():
    rec = Recorder(scenario="s", quantizer="none", dt=0.01, steps=50, x0=np.zeros((2, 2)),
                   yr_of=lambda t: np.zeros(len(t)))
    x, u, qu, _, _ = known_signal(50)
    rec.add(x, u, qu)
    r = rec.finish(None)
    assert not np.any(r.lam) and not np.any(r.theta) and r.theta.shape == (51, 2, 2, 1)
    assert all(a["drift_per_1e4_s"] is None for a in r.metrics()["agents"])


@pytest.mark.parametrize("bad, error", [(0, ValueError), (-3, ValueError), (2.5, TypeError), (True, TypeError),
                                        ("7", TypeError)])
def test_record_every_is_checked(bad, error):
    with pytest.raises(error, match="record_every must be an integer >= 1"):
        check_record_every(bad)
    with pytest.raises(error, match="record_every"):
        simulate(scenario.load("example1"), duration=0.1, record_every=bad)
    assert check_record_every(np.int64(3)) == 3


def test_the_recorder_refuses_more_ticks_than_planned():
    rec = known_recorder(10, 3)
    x, u, qu, theta, lam = known_signal(12)
    with pytest.raises(ValueError, match="more ticks than planned"):
        rec.add(x, u, qu, theta, lam)


def _peak_bytes(fn) -> int:
    tracemalloc.start()
    try:
        fn()
        return tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


def test_memory_does_not_grow_with_the_horizon():
    """10x the horizon at a fixed record size costs no more memory (numpy's buffers are traced
    by tracemalloc); the full record (K = 1) does grow, which shows the measurement can see it."""
    sc = scenario.load("example1")
    D = 100.0  # 10,000 ticks; 10 D: 100,000 ticks
    short = _peak_bytes(lambda: simulate(sc, duration=D, record_every=1000))
    long = _peak_bytes(lambda: simulate(sc, duration=10 * D, record_every=10_000))  # 101 rows each
    assert long - short < 2 * 2**20, (short, long)
    assert long < 6 * 2**20
    full = _peak_bytes(lambda: simulate(sc, duration=10 * D))
    row = 8 * (6 + 3 + 3 + 30 + 6 + 1)  # x, u, qu, theta, lam, yr of one tick
    assert full > 0.9 * 100_000 * row


def test_a_result_built_from_arrays_streams_them_through_a_recorder():
    r = simulate(moving("example1"), duration=20.0)
    bare = dataclasses.replace(r, summary=None)  # e.g. loaded from an --out file
    assert bare.metrics() == r.metrics()
    with pytest.raises(ValueError, match="decimated"):
        dataclasses.replace(simulate(scenario.load("example1"), duration=1.0, record_every=3), summary=None).metrics()


def test_drift_is_the_trend_not_an_oscillation():
    """lambda rising steadily and |theta| oscillating (as it does following d(t)): the drift is
    the least-squares slope over the second half, the rise's rate and ~0 for the oscillation,
    where the difference of the two ends would report the oscillation's phase."""
    from pyfc.record import Recorder

    N, n, steps, dt = 1, 2, 100000, 0.01
    t = np.arange(1, steps + 1) * dt
    lam = np.zeros((steps, N, n))
    lam[:, 0, 1] = 0.2 + 1e-3 * t  # 10 per 1e4 s
    theta = np.zeros((steps, N, n, 1))
    theta[:, 0, 1, 0] = 2.0 + np.sin(2 * np.pi * t / 7.3)  # period 7.3 s, |theta| in [1, 3]
    rec = Recorder(scenario="s", quantizer="none", dt=dt, steps=steps, x0=np.zeros((N, n)),
                   yr_of=lambda k: np.zeros(len(k)), lam0=np.array([[0.0, 0.2]]), theta0=np.full((N, n, 1), 2.0),
                   rules=[[0, 1]], record_every=10)
    x, u = np.zeros((steps, N, n)), np.zeros((steps, N))
    for a in range(0, steps, 1000):
        rec.add(x[a: a + 1000], u[a: a + 1000], u[a: a + 1000], theta[a: a + 1000], lam[a: a + 1000])
    d = rec.finish().metrics()["agents"][0]["drift_per_1e4_s"]
    assert d["lambda"][1] == pytest.approx(10.0, rel=1e-6)
    # a line fitted over a window W to A sin(w t + c) has |slope| <= 12 A (W / w + 2 / w^2) / W^3
    W, w = steps * dt / 2, 2 * np.pi / 7.3
    assert abs(d["theta_norm"][1]) <= 12 * (W / w + 2 / w**2) / W**3 * 1e4
    ends = (theta[-1, 0, 1, 0] - theta[steps // 2 - 1, 0, 1, 0]) / W * 1e4
    assert abs(ends) > 20 * abs(d["theta_norm"][1])  # what the ends' difference would have said


# -- the tail window, pinned: the last 10 % of the horizon is state rows w..d with
# w = floor(9 d / 10) (integer arithmetic, docs/output.md), control ticks k >= w for the jumps

def tail_start(d):
    return 9 * d // 10


def spiky_run(d, rows, ticks, K, sizes, stop_at=None):
    """|y - y_r| = 1e-3 at every state row except rows {row: error}; s jumps only at the given
    control ticks. Returns the metrics of the run fed in chunks (stopped after stop_at ticks)."""
    N = 2
    err = np.full(d + 1, 1e-3)
    for r, v in rows.items():
        err[r] = v
    s = np.zeros(d)
    for k in ticks:  # a jump at tick k: s_k differs from s_(k-1)
        s[k:] = 1.0 - s[k - 1]
    x = np.zeros((d, N, 2))
    x[:, :, 0] = (2.0 + err[1:])[:, None]
    u = np.repeat(s[:, None], N, axis=1)
    rec = Recorder(scenario="tail", quantizer="none", dt=0.01, steps=d, x0=np.array([[2.0 + err[0], 0.0]] * N),
                   yr_of=lambda t: np.full(len(t), 2.0), record_every=K)
    done = d if stop_at is None else stop_at
    feed(rec, (x[:done], u[:done], u[:done]), sizes)
    return rec.finish(None if stop_at is None else "stopped").metrics()


@pytest.mark.parametrize("d", [10, 11, 19, 997, 1000, 1003, 4099])
@pytest.mark.parametrize("K, sizes", [(1, [10**6]), (1, [3, 1, 250]), (7, [13]), (64, [4096])])
def test_the_tail_window_is_the_last_tenth_of_the_horizon(d, K, sizes):
    w = tail_start(d)
    assert w == int(np.floor(0.9 * d)) and d - w == -(-d // 10)  # at least 10 % of the ticks
    # large at the start and just before the window, small inside: neither must count
    m = spiky_run(d, {0: 7.0, w - 1: 5.0, d: 0.25}, [], K, sizes)
    assert [a["tail_max_abs_error"] for a in m["agents"]] == pytest.approx([0.25, 0.25], rel=1e-12)
    assert m["tail_window_s"] == pytest.approx([w * 0.01, d * 0.01], rel=1e-12)
    # small before, large at the window's first row: it must count
    m = spiky_run(d, {w: 3.0}, [], K, sizes)
    assert [a["tail_max_abs_error"] for a in m["agents"]] == pytest.approx([3.0, 3.0], rel=1e-12)
    # jumps at ticks w - 1 (outside) and w (inside): one in the window, two in the run
    m = spiky_run(d, {}, [w - 1, w], K, sizes)
    for a in m["agents"]:
        assert a["jumps"] == 2
        assert a["steady_jumps_per_s"] == pytest.approx(1 / ((d - w) * 0.01), rel=1e-12)


@pytest.mark.parametrize("done", [537, 100, 11])
def test_a_stopped_run_takes_the_last_tenth_of_the_ticks_it_completed(done):
    w = tail_start(done)
    m = spiky_run(1000, {w - 1: 5.0, done: 0.25}, [], 1, [17], stop_at=done)
    assert m["agents"][0]["tail_max_abs_error"] == pytest.approx(0.25, rel=1e-12)
    m = spiky_run(1000, {w: 4.0}, [w - 1, w], 1, [17], stop_at=done)
    assert m["agents"][0]["tail_max_abs_error"] == pytest.approx(4.0, rel=1e-12)
    assert m["agents"][0]["steady_jumps_per_s"] == pytest.approx(1 / ((done - w) * 0.01), rel=1e-12)


def test_the_summary_keys_are_the_documented_ones():
    """docs/output.md's top-level keys and their values (mutation testing found the names unpinned)."""
    m = known_recorder(100, 1)
    x, u, qu, theta, lam = known_signal(100)
    m.add(x, u, qu, theta, lam)
    s = m.finish(None).metrics()
    assert {"scenario", "quantizer", "dt", "steps", "agents", "total_jumps", "bounded", "steady_jumps_per_s",
            "tail_window_s", "drift_window_s"} <= set(s)
    assert (s["scenario"], s["quantizer"], s["dt"], s["steps"]) == ("known", "hysteresis", 0.01, 100)


# ------------------------------------------------- gaps the mutation run found (docs/mutation.md)

def stopped_with_control(s, stop_at):
    """Metrics of a 100-tick run of one agent stopped after stop_at ticks, its control s."""
    d = 100
    x = np.zeros((d, 1, 2))
    x[:, 0, 0] = 2.0
    u = np.asarray(s, dtype=float)[:, None]
    rec = Recorder(scenario="stop", quantizer="none", dt=0.01, steps=d, x0=np.array([[2.0, 0.0]]),
                   yr_of=lambda t: np.full(len(t), 2.0))
    feed(rec, (x[:stop_at], u[:stop_at], u[:stop_at]), [stop_at])
    return rec.finish("stopped").metrics()["agents"][0]


def test_a_run_stopped_after_two_ticks_counts_a_jump_at_tick_1():
    # done = 2: the tail starts at tick 1, and the jump from tick 0 to tick 1 is in it
    s = np.zeros(100)
    s[1:] = 1.0
    a = stopped_with_control(s, 2)
    assert a["jumps"] == 1
    assert a["steady_jumps_per_s"] == pytest.approx(1 / 0.01, rel=1e-12)


@pytest.mark.parametrize("size, jumps", [(1e-6, 0), (2e-6, 1)])
def test_a_stopped_runs_jump_is_a_change_above_the_threshold(size, jumps):
    s = np.zeros(100)
    s[45:] = size  # exactly the threshold (1e-6) is not a jump
    a = stopped_with_control(s, 50)
    assert a["jumps"] == jumps
    assert a["steady_jumps_per_s"] == pytest.approx(jumps / (0.01 * (50 - 45)), rel=1e-12)
