"""Fuzzy basis: partition of unity, exact Jacobian, agreement with the numpy reference."""
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from pyfc import FuzzyBasis
from pyfc.fuzzy import MAX_INPUTS, MAX_RULES
from pyfc.reference import fuzzy_basis

PAPER_CENTRES = [2.0, 1.0, 0.0, -1.0, -2.0]  # exp(-(x - 3 + w)^2 / 8), w = 1..5: sigma = 2


def random_basis(rng, n, m):
    return rng.uniform(-3, 3, (m, n)), rng.uniform(0.3, 3.0, (m, n))


@settings(max_examples=200, deadline=None)
@given(n=st.integers(1, MAX_INPUTS), m=st.integers(1, 8), seed=st.integers(0, 2**32 - 1),
       scale=st.sampled_from([1.0, 10.0, 1e3]))
def test_basis_is_a_partition_of_unity(n, m, seed, scale):
    rng = np.random.default_rng(seed)
    c, s = random_basis(rng, n, m)
    phi, _ = FuzzyBasis(c, s).eval(rng.uniform(-scale, scale, n))
    assert np.all(phi >= 0) and np.all(np.isfinite(phi))
    assert abs(phi.sum() - 1.0) <= 1e-14


@settings(max_examples=100, deadline=None)
@given(n=st.integers(1, MAX_INPUTS), m=st.integers(1, 8), seed=st.integers(0, 2**32 - 1))
def test_jacobian_matches_central_differences(n, m, seed):
    rng = np.random.default_rng(seed)
    c, s = random_basis(rng, n, m)
    f = FuzzyBasis(c, s)
    x = rng.uniform(-3, 3, n)
    _, jac = f.eval(x)
    h = 1e-6
    for k in range(n):
        e = np.zeros(n)
        e[k] = h
        fd = (f.eval(x + e)[0] - f.eval(x - e)[0]) / (2 * h)
        np.testing.assert_allclose(jac[:, k], fd, rtol=1e-6, atol=1e-9)


def test_c_agrees_with_reference_on_random_vectors():
    """1e-12 relative per element. A Jacobian entry phi_w (g_wk - mean_k) can cancel
    to near 0; it then has only the absolute precision of its terms, so the floor
    is 1e-14 of phi_w (|g_wk| + sum_v phi_v |g_vk|)."""
    rng = np.random.default_rng(20251111)
    for _ in range(500):
        n, m = rng.integers(1, MAX_INPUTS + 1), rng.integers(1, 9)
        c, s = random_basis(rng, n, m)
        x = rng.uniform(-5, 5, n)
        phi, jac = FuzzyBasis(c, s).eval(x)
        phi_ref, jac_ref = fuzzy_basis(x, c, s)
        np.testing.assert_allclose(phi, phi_ref, rtol=1e-12, atol=0)
        g = np.abs(x[None, :] - c) / s**2
        terms = phi_ref[:, None] * (g + phi_ref @ g)
        assert np.all(np.abs(jac - jac_ref) <= 1e-12 * np.abs(jac_ref) + 1e-14 * terms)


def test_paper_basis_far_from_all_centres_is_defined():
    f = FuzzyBasis.grid(PAPER_CENTRES, 2.0, 3)
    for x in ([1e6, 1e6, 1e6], [-1e6, 0.0, 3.0], [40.0, 40.0, 40.0]):
        phi, jac = f.eval(x)
        assert np.all(np.isfinite(phi)) and np.all(np.isfinite(jac))
        assert phi.sum() == pytest.approx(1.0, abs=1e-15)
    # every product underflows at 1e6, yet the rule nearest in the metric takes the weight
    phi, _ = f.eval([1e6, 1e6, 1e6])
    assert phi[0] == 1.0  # centre 2 is nearest


def test_grid_matches_the_paper_membership():
    f = FuzzyBasis.grid(PAPER_CENTRES, 2.0, 2)
    x = np.array([0.6, 0.45])
    mu = np.array([[np.exp(-((xk - 3 + w) ** 2) / 8) for xk in x] for w in range(1, 6)])
    prod = mu.prod(axis=1)
    np.testing.assert_allclose(f.eval(x)[0], prod / prod.sum(), rtol=1e-14)


@pytest.mark.parametrize("centres, sigmas, match", [
    (np.zeros((2, 0)), np.ones((2, 0)), "n_inputs"),
    (np.zeros((2, MAX_INPUTS + 1)), np.ones((2, MAX_INPUTS + 1)), "n_inputs"),
    (np.zeros((0, 2)), np.ones((0, 2)), "n_rules"),
    (np.zeros((MAX_RULES + 1, 2)), np.ones((MAX_RULES + 1, 2)), "n_rules"),
    ([[np.nan, 0.0]], [[1.0, 1.0]], "centres"),
    ([[np.inf, 0.0]], [[1.0, 1.0]], "centres"),
    ([[0.0, 0.0]], [[0.0, 1.0]], "sigma"),
    ([[0.0, 0.0]], [[-1.0, 1.0]], "sigma"),
    ([[0.0, 0.0]], [[np.nan, 1.0]], "sigma"),
    ([[0.0, 0.0]], [[np.inf, 1.0]], "sigma"),
    ([[0.0, 0.0]], [[1e-200, 1.0]], "sigma"),
])
def test_invalid_basis_parameters_raise(centres, sigmas, match):
    with pytest.raises(ValueError, match=match):
        FuzzyBasis(centres, sigmas)


def test_shape_errors_name_the_argument():
    with pytest.raises(ValueError, match="sigmas must have the shape"):
        FuzzyBasis(np.zeros((3, 2)), np.ones((2, 2)))
    with pytest.raises(ValueError, match="centres must have shape"):
        FuzzyBasis(np.zeros(3), np.ones(3))
    f = FuzzyBasis.grid(PAPER_CENTRES, 2.0, 2)
    with pytest.raises(ValueError, match="x must have shape"):
        f.eval([1.0, 2.0, 3.0])
    with pytest.raises(TypeError, match="x must be an array of real numbers"):
        f.eval(["a", "b"])
    with pytest.raises(ValueError, match="NaN or infinite"):
        f.eval([np.nan, 0.0])
