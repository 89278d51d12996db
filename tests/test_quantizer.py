"""Quantizers: sector bound, admissible levels, symmetry, hysteresis, thresholds, errors."""
import bisect
import math
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from pyfc import Quantizer, QuantizerRangeError, rho_from_delta
from pyfc.quantizer import MAX_LEVELS
from pyfc.reference import QuantizerRef

MODES = [("log", "relay"), ("hysteresis", "relay"), ("hysteresis", "literal")]
params = st.tuples(st.floats(1e-3, 1.0), st.floats(0.05, 0.95))


def walk(seed, n=400, amplitude=1.0):
    """A random walk whose largest |u| is amplitude."""
    rng = np.random.default_rng(seed)
    w = np.cumsum(rng.normal(0, 1, n))
    return w / max(np.abs(w).max(), 1e-300) * amplitude


# How far fc_quantizer_init's table may lie from the exact levels, relative; U = 2^-53, the
# unit roundoff of double. u_k = pow(rho, 1-k) * u_min: libm's pow within 1 ulp of the exact
# power (<= 2U; the C standard promises nothing, glibc and musl document 0.54 ulp), then the
# product's rounding (<= U): about 3U. u_k(1+delta) = u_k * (1 + delta) adds: delta =
# (1-rho)/(1+rho) in three roundings (relative error theta <= (1+U)^2/(1-U) - 1, about 3U),
# of which 1 + delta keeps less than half (delta/(1+delta) < 1/2), the rounding of 1 + delta
# and of the product: about 6.5U. Measured here: 1.9U and 3.1U at most (300 random tables).
U = Fraction(1, 2**53)
LEVEL_TOL = (1 + 2 * U) * (1 + U) - 1
_DELTA_TOL = (1 + U) ** 2 / (1 - U) - 1
UPPER_TOL = (1 + LEVEL_TOL) * (1 + _DELTA_TOL / 2) * (1 + U) * (1 + U) - 1


def exact_levels(q: Quantizer) -> list[tuple[Fraction, Fraction]]:
    """(level, tolerance) of each code 0..2K in exact arithmetic: 0, u_1, u_1(1+delta), u_2, ...
    (the log quantizer's codes 2k are unused). The C core and numpy's array power may each
    be an ulp or two off these levels, differently on different CPUs; these are not."""
    rho, u_min = Fraction(q.rho), Fraction(q.u_min)
    one_plus_delta = 1 + (1 - rho) / (1 + rho)
    out, uk = [(Fraction(0), Fraction(0))], u_min
    for _ in range(q.n_levels):
        out += [(uk, LEVEL_TOL), (uk * one_plus_delta, UPPER_TOL)]
        uk /= rho
    return out


def admissible_levels(q: Quantizer) -> list[tuple[Fraction, Fraction]]:
    """0 and u_k; u_k(1+delta) too for the hysteresis quantizer."""
    levels = exact_levels(q)
    return levels if q.kind == "hysteresis" else [levels[0]] + levels[1::2]


def assert_distinguishable(levels: list[tuple[Fraction, Fraction]]) -> list[tuple[Fraction, Fraction]]:
    """Sorted; each level's tolerance window clear of its neighbours', so that a float
    can lie within the tolerance of one level at most."""
    levels = sorted(set(levels))
    for (a, ta), (b, tb) in zip(levels, levels[1:]):
        assert a * (1 + ta) < b * (1 - tb), (float(a), float(b))
    return levels


def matching_level(m: float, levels: list[tuple[Fraction, Fraction]]) -> int | None:
    """Index of the one level within whose tolerance |m| lies, or None."""
    a = Fraction(abs(m))
    i = bisect.bisect_left(levels, (a, Fraction(0)))
    for j in (i - 1, i):
        if 0 <= j < len(levels) and abs(a - levels[j][0]) <= levels[j][1] * levels[j][0]:
            return j
    return None


@pytest.mark.parametrize("kind, reading", MODES)
@settings(max_examples=60, deadline=None)
@given(p=params, seed=st.integers(0, 2**32 - 1))
def test_sector_bound_and_admissible_levels(kind, reading, p, seed):
    u_min, rho = p
    q = Quantizer(kind, u_min, rho=rho, reading=reading)
    u = walk(seed, amplitude=min(20 * u_min, 0.9 * q.u_max))
    out = q.run(u)
    big = np.abs(u) > u_min
    assert np.all(np.abs(out[big] - u[big]) <= q.delta * np.abs(u[big]) * (1 + 1e-12))
    assert np.all(np.abs(out[~big] - u[~big]) <= u_min * (1 + 1e-12))
    allowed = assert_distinguishable(admissible_levels(q))
    hit = {}
    for m in np.unique(np.abs(out)):
        j = matching_level(m, allowed)
        assert j is not None, f"|q| = {m!r} is no admissible level"
        assert hit.setdefault(j, m) == m  # and one float per level
    assert np.all((np.sign(out) == np.sign(u)) | (out == 0))


@pytest.mark.parametrize("u_min, rho", [(0.01, 0.9 / 1.1), (1.0, 0.35546875), (0.625, 0.625), (1e-3, 0.95),
                                        (0.5, 0.05)])
def test_level_table_is_the_definition_to_rounding(u_min, rho):
    """Every code's magnitude, all MAX_LEVELS levels, within the stated bound of the exact level.
    (1.0, 0.35546875) and 0.625**-5 are where numpy's AVX-512 power is an ulp off libm's."""
    q = Quantizer("hysteresis", u_min, rho=rho)
    table = q.levels()
    exact = exact_levels(q)
    assert len(table) == len(exact) == 2 * MAX_LEVELS + 1
    assert_distinguishable(exact)
    for c, (m, (level, tol)) in enumerate(zip(table, exact)):
        assert abs(Fraction(m) - level) <= tol * level, (c, m, float(level))


@pytest.mark.parametrize("kind, reading", MODES + [("none", "relay")])
@settings(max_examples=40, deadline=None)
@given(p=params, seed=st.integers(0, 2**32 - 1))
def test_odd_symmetry(kind, reading, p, seed):
    u = walk(seed, amplitude=20 * p[0])
    a = Quantizer(kind, p[0], rho=p[1], reading=reading).run(u)
    b = Quantizer(kind, p[0], rho=p[1], reading=reading).run(-u)
    np.testing.assert_array_equal(a, -b)


@pytest.mark.parametrize("kind, reading", MODES)
@settings(max_examples=40, deadline=None)
@given(p=params, seed=st.integers(0, 2**32 - 1), repeat=st.integers(2, 6))
def test_unchanged_input_holds_the_output(kind, reading, p, seed, repeat):
    u = np.repeat(walk(seed, 100, amplitude=20 * p[0]), repeat)
    out = Quantizer(kind, p[0], rho=p[1], reading=reading).run(u)
    same = u[1:] == u[:-1]
    assert np.all(out[1:][same] == out[:-1][same])


@pytest.mark.parametrize("kind, reading", MODES + [("none", "relay")])
@settings(max_examples=60, deadline=None)
@given(p=params, seed=st.integers(0, 2**32 - 1))
def test_c_matches_reference_exactly(kind, reading, p, seed):
    u_min, rho = p
    q = Quantizer(kind, u_min, rho=rho, reading=reading, n_levels=40)
    u = walk(seed, 300, amplitude=min(30 * u_min, q.u_max))
    got = q.run(u)
    ref = QuantizerRef(kind, u_min, rho, n_levels=40, reading=reading).run(u)
    np.testing.assert_array_equal(got, ref)


def band_oscillation(q: Quantizer, k: int = 5, n: int = 400) -> np.ndarray:
    """Rise into the band (u_k, u_{k+1}] of the level u_k(1+delta), then oscillate
    inside it across the log quantizer's threshold u_k/(1-delta)."""
    uk = q.rho ** (1 - k) * q.u_min
    lo, hi = uk * 1.02, uk * (1 + q.delta) / (1 - q.delta) * 0.98
    assert lo < uk / (1 - q.delta) < hi
    return np.concatenate([np.linspace(0, hi, 50), lo + (hi - lo) * (0.5 + 0.5 * np.sin(np.arange(n)))])


def jumps(x):
    return int(np.count_nonzero(np.abs(np.diff(x)) > 1e-12))


def test_relay_hysteresis_never_switches_inside_one_band_but_log_does():
    hyst = Quantizer("hysteresis", 0.01, delta=0.1, reading="relay")
    u = band_oscillation(hyst)
    settle = 50
    assert jumps(hyst.run(u)[settle:]) == 0
    log_out = Quantizer("log", 0.01, delta=0.1).run(u)
    assert jumps(log_out[settle:]) > 100
    # the literal reading toggles on every reversal: that is what it means
    lit = Quantizer("hysteresis", 0.01, delta=0.1, reading="literal").run(u)
    assert jumps(lit[settle:]) > 100


def thresholds(q: Quantizer):
    """The thresholds to the last bit, as the switching tests need: from the reference's
    levels, whose scalar ** is libm's pow, the function fc_quantizer_init calls, in the same
    process (numpy's array power is not: its SIMD loops may differ from libm by an ulp)."""
    ref = QuantizerRef(q.kind, q.u_min, q.rho, n_levels=q.n_levels, reading=q.reading)
    uk = np.array([ref.level(k) for k in range(1, q.n_levels + 1)])
    rise = np.empty(2 * q.n_levels)
    rise[0::2], rise[1::2] = uk, uk / (1 - q.delta)
    fall = np.concatenate([[q.u_min / (1 + q.delta)], rise[:-1]])
    return rise, fall


@pytest.mark.parametrize("reading", ["relay", "literal"])
@pytest.mark.parametrize("u_min, delta", [(0.01, 0.1), (0.02, 0.1), (0.5, 0.3)])
def test_monotone_sweeps_switch_exactly_at_the_definition_thresholds(reading, u_min, delta):
    """Rising, code c starts just above its threshold T_c (at T_c the output is c-1);
    falling, code c-1 starts exactly at T_c. Thresholds computed from the definition.
    At exactly u_min/(1+delta) the falling column is silent and both readings give 0."""
    K = 12
    q = Quantizer("hysteresis", u_min, delta=delta, reading=reading, n_levels=K)
    rise, fall = thresholds(q)  # rise[c-1], fall[c-1]: the thresholds of code c
    probe, expected = [], []
    for c in range(1, 2 * K):
        probe += [rise[c - 1], np.nextafter(rise[c - 1], np.inf)]
        expected += [c - 1, c]
    probe.append(rise[2 * K - 1])  # u_max itself: still code 2K-1
    expected.append(2 * K - 1)
    got = []
    for v in probe:
        q.step(v)
        got.append(q.last_code)
    assert got == expected
    # now fall from u_max down through every falling threshold
    probe, expected = [], []
    for c in range(2 * K - 1, 0, -1):
        probe += [np.nextafter(fall[c - 1], np.inf), fall[c - 1]]
        expected += [c, c - 1]
    got = []
    for v in probe:
        q.step(v)
        got.append(q.last_code)
    assert got == expected


def test_log_quantizer_thresholds():
    q = Quantizer("log", 0.01, delta=0.1, n_levels=10)
    rise, _ = thresholds(q)
    upper = rise[1::2]  # u_k / (1 - delta)
    dead = 0.01 / 1.1
    assert q.step(dead) == 0.0 and q.step(np.nextafter(dead, 1)) == pytest.approx(0.01, rel=0)
    for k, t in enumerate(upper[:-1], start=1):
        assert q.last_code in range(0, 2 * 10 + 1)
        q.step(t)
        assert q.last_code == 2 * k - 1
        q.step(np.nextafter(t, np.inf))
        assert q.last_code == 2 * k + 1


def test_pass_through_is_identity():
    u = walk(1, amplitude=100.0)
    np.testing.assert_array_equal(Quantizer("none", 0.01, delta=0.1).run(u), u)


@pytest.mark.parametrize("kwargs, match", [
    (dict(rho=0.0), "rho must be finite and lie in \\(0, 1\\)"),
    (dict(rho=1.0), "rho must be finite and lie in \\(0, 1\\)"),
    (dict(rho=-0.5), "rho must be finite and lie in \\(0, 1\\)"),
    (dict(rho=math.nan), "rho must be finite and lie in \\(0, 1\\)"),
    (dict(rho=math.inf), "rho must be finite and lie in \\(0, 1\\)"),
    (dict(rho=0.8, u_min=0.0), "u_min must be finite and >= 2 x the smallest normal"),
    (dict(rho=0.8, u_min=-1.0), "u_min must be finite and >= 2 x the smallest normal"),
    (dict(rho=0.8, u_min=math.nan), "u_min must be finite and >= 2 x the smallest normal"),
    (dict(rho=0.8, u_min=math.inf), "u_min must be finite and >= 2 x the smallest normal"),
    # regression (fuzzing): a subnormal u_min's levels lose precision and break the sector bound
    (dict(rho=0.8, u_min=1.7e-319), "u_min must be finite and >= 2 x the smallest normal"),
    (dict(rho=0.8, u_min=3e-308), "u_min must be finite and >= 2 x the smallest normal"),
    (dict(rho=0.8, n_levels=0), f"n_levels must be in 1..{MAX_LEVELS}"),
    (dict(rho=0.8, n_levels=MAX_LEVELS + 1), f"n_levels must be in 1..{MAX_LEVELS}"),
    (dict(rho=1e-10, n_levels=MAX_LEVELS), "overflow"),
    (dict(delta=1.5), "delta must lie in \\(0, 1\\)"),
    (dict(rho=0.5, delta=0.1), "exactly one of rho"),
    (dict(), "exactly one of rho"),
    (dict(rho=0.5, kind="cubic"), "kind must be one of"),
    (dict(rho=0.5, reading="lazy"), "reading must be one of"),
])
def test_invalid_parameters_raise_value_error(kwargs, match):
    kwargs = dict(kwargs)
    kind = kwargs.pop("kind", "hysteresis")
    u_min = kwargs.pop("u_min", 0.01)
    with pytest.raises(ValueError, match=match):
        Quantizer(kind, u_min, **kwargs)


def test_type_errors():
    with pytest.raises(TypeError, match="u_min must be a real number"):
        Quantizer("log", "0.1", rho=0.5)
    with pytest.raises(TypeError, match="n_levels must be an integer"):
        Quantizer("log", 0.1, rho=0.5, n_levels=2.5)
    with pytest.raises(TypeError, match="kind must be a string"):
        Quantizer(2, 0.1, rho=0.5)


@pytest.mark.parametrize("kind", ["log", "hysteresis"])
def test_bad_inputs_raise_and_lose_nothing(kind):
    q = Quantizer(kind, 0.01, delta=0.1, n_levels=20)
    before = q.step(0.05)
    code = q.last_code
    for bad in (math.nan, math.inf, -math.inf):
        with pytest.raises(ValueError, match="NaN or infinite"):
            q.step(bad)
        assert q.last_code == code
    with pytest.raises(QuantizerRangeError, match="u_max"):
        q.step(q.u_max * 1.0001)
    assert q.last_code == code
    assert q.step(0.05) == before  # state intact: the same input holds
    with pytest.raises(ValueError, match="at sample 2"):
        q.run([0.05, 0.06, math.nan, 0.07])


def test_delta_and_rho_are_one_parameter():
    assert rho_from_delta(0.1) == pytest.approx(0.9 / 1.1)
    q = Quantizer("log", 0.01, delta=0.1)
    assert q.delta == pytest.approx(0.1, rel=1e-15)


@pytest.mark.parametrize("reading", ["relay", "literal"])
def test_falling_onto_the_silent_point_keeps_the_sector_bound(reading):
    """From far above straight to u_min/(1+delta): holding the old level (the spec's
    literal rule) would put q = 4.27 against u = 0.075; the bound needs |q - u| <= u_min."""
    q = Quantizer("hysteresis", 0.1, rho=0.5, reading=reading)
    q.step(5.0)
    edge = 0.1 / (1 + q.delta)
    out = q.step(edge)
    assert abs(out - edge) <= 0.1
    assert out == 0.0


def test_defaults_are_the_papers_hysteresis_quantizer():
    q = Quantizer(rho=0.5)
    assert (q.kind, q.u_min, q.n_levels) == ("hysteresis", 0.01, MAX_LEVELS)


def test_reset_forgets_the_state():
    """The hysteresis output depends on the last code; reset returns to a fresh quantizer's."""
    q, fresh = Quantizer("hysteresis", 0.1, rho=0.5), Quantizer("hysteresis", 0.1, rho=0.5)
    q.run(np.array([0.2, 0.4, 0.8]))
    assert q.last_code != 0
    q.reset()
    assert q.last_code == 0
    u = np.array([0.15, 0.12, -0.3, 0.05])
    np.testing.assert_array_equal(q.run(u), fresh.run(u))


# ------------------------------------------------- gaps the mutation run found (docs/mutation.md)

@pytest.mark.parametrize("real", ["float64", "float32"])
def test_run_is_step_by_step_in_the_quantizers_arithmetic(real):
    # run hands the C core a buffer of the backend's scalar: float32 bytes for float32
    u = walk(3, amplitude=2.0)
    q_run, q_step = (Quantizer("hysteresis", 0.01, delta=0.2, real=real) for _ in range(2))
    out = q_run.run(u)
    assert out.dtype == (np.float32 if real == "float32" else np.float64)
    want = np.array([q_step.step(float(np.float32(x)) if real == "float32" else x) for x in u], dtype=out.dtype)
    np.testing.assert_array_equal(out, want)
    assert q_run.last_code == q_step.last_code


def test_run_refuses_an_array_that_is_not_a_sequence():
    with pytest.raises(ValueError, match="u"):
        Quantizer("log", 0.01, rho=0.5).run(np.ones((2, 2)))


@pytest.mark.parametrize("n", [2**31, -2**31, 2**63])
def test_n_levels_beyond_a_c_int_is_a_value_error(n):
    with pytest.raises(ValueError, match="n_levels must be in 1"):
        Quantizer("log", 0.01, rho=0.5, n_levels=n)
