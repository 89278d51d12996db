"""The pure-Python reference controller (nested dual numbers) checked on its own.

(a) every first partial of alpha_q against 4-point central differences;
(b) K_q against the directional finite-difference time derivative of alpha_{q-1}
    along the vector field it is meant to represent;
(c) the paper's Example 1 (n = 2) against the closed-form formulas of
    shared/spec/controller.md section 3, written out by hand below.
Plus unit tests of the dual numbers themselves.
"""
import math

import numpy as np
import pytest

from pyfc.reference import duals as D
from pyfc.reference import controller as C
from pyfc.reference.fuzzy import fuzzy_basis


# =========================================================================== dual numbers

def _f(x, y, z):  # exp(x y) sqrt(1 + z^2)
    return D.exp(x * y) * D.sqrt(1.0 + z * z)


X0, Y0, Z0 = 0.3, -0.7, 1.2


def _d(f, args, *ks):
    """Nested partial: d^len(ks) f / d args[ks[0]] d args[ks[1]] ..."""
    if not ks:
        return f(*args)
    k, rest = ks[0], ks[1:]
    return D.partial(lambda *a: _d(f, list(a), *rest), args, k)


def test_dual_first_and_second_partials():
    x, y, z = X0, Y0, Z0
    E, Q = math.exp(x * y), math.sqrt(1 + z * z)
    a = [x, y, z]
    assert _d(_f, a, 0) == pytest.approx(y * E * Q, rel=1e-15)
    assert _d(_f, a, 2) == pytest.approx(E * z / Q, rel=1e-15)
    assert _d(_f, a, 0, 1) == pytest.approx((1 + x * y) * E * Q, rel=1e-14)
    assert _d(_f, a, 1, 0) == pytest.approx((1 + x * y) * E * Q, rel=1e-14)
    assert _d(_f, a, 2, 2) == pytest.approx(E / Q**3, rel=1e-14)
    assert _d(_f, a, 0, 0) == pytest.approx(y * y * E * Q, rel=1e-14)


def test_dual_third_partials():
    x, y, z = X0, Y0, Z0
    E, Q = math.exp(x * y), math.sqrt(1 + z * z)
    a = [x, y, z]
    want_xyz = (1 + x * y) * E * z / Q
    for order in [(0, 1, 2), (2, 1, 0), (1, 2, 0)]:
        assert _d(_f, a, *order) == pytest.approx(want_xyz, rel=1e-14)
    assert _d(_f, a, 0, 0, 0) == pytest.approx(y**3 * E * Q, rel=1e-14)
    assert _d(_f, a, 2, 2, 2) == pytest.approx(-3 * z * E / Q**5, rel=1e-13)
    # d^3/dx^2 dy: d/dy (y^2 E) = (2y + x y^2) E
    assert _d(_f, a, 0, 0, 1) == pytest.approx((2 * y + x * y * y) * E * Q, rel=1e-14)


def test_dual_fourth_order_tanh():
    # d^4/dx^4 tanh at x: with t = tanh: t' = 1-t^2, t'' = -2t t', t''' = (6t^2-2) t',
    # t'''' = (-24 t^3 + 16 t) t'
    x = 0.37
    t = math.tanh(x)
    d4 = _d(lambda u: D.tanh(u), [x], 0, 0, 0, 0)
    assert d4 == pytest.approx((-24 * t**3 + 16 * t) * (1 - t * t), rel=1e-13)


def test_no_perturbation_confusion():
    # d/dx [ x * d/dy (x + y) ]  = 1 ; an untagged implementation returns 2.
    r = D.derivative(lambda x: x * D.derivative(lambda y: x + y, 1.0), 1.0)
    assert r == 1.0
    # d/dx [ x * d/dy (x * y) |_{y=2} ] = 2x at x = 3 -> 6
    r = D.derivative(lambda x: x * D.derivative(lambda y: x * y, 2.0), 3.0)
    assert r == pytest.approx(6.0, rel=1e-15)


def test_dual_arithmetic_misc():
    # quotient, integer powers (incl. negative), log, sin/cos, comparisons
    f = lambda x: (x**3 - 2.0) / (1.0 + x * x) + x**-2 + D.log(x) * D.sin(x) - D.cos(2.0 * x)
    x = 0.8
    want = ((3 * x**2 * (1 + x * x) - (x**3 - 2) * 2 * x) / (1 + x * x) ** 2 - 2 * x**-3
            + math.sin(x) / x + math.log(x) * math.cos(x) + 2 * math.sin(2 * x))
    assert D.derivative(f, x) == pytest.approx(want, rel=1e-14)
    a = D.Dual(1.0, 5.0, D.new_tag())
    assert a < 2.0 and a > 0.5 and 2.0 > a and a == 1.0 and -a < 0
    assert D.sign(-a) == -1.0 and D.primal(D.absval(-a)) == 1.0
    # numpy scalars defer to the dual
    assert isinstance(np.float64(2.0) * a, D.Dual)


@pytest.mark.parametrize("p", [3, 5])
def test_odd_roots_derivatives(p):
    # exact: R = (abar/2^(p-1))^(1/p), R' = 1/(p 2^(p-1) R^(p-1)),
    #        R'' = -(p-1)/(p 2^(p-1)) R^(-p) R'
    for ab in (0.7, -1.9):
        R = C.odd_root(ab, p, "exact", 0.0)
        w = ab / 2 ** (p - 1)
        assert R == pytest.approx(math.copysign(abs(w) ** (1 / p), w), rel=1e-15)
        r1 = D.derivative(lambda z: C.odd_root(z, p, "exact", 0.0), ab)
        r1w = 1 / (p * 2 ** (p - 1) * R ** (p - 1))
        assert r1 == pytest.approx(r1w, rel=1e-14)
        r2 = _d(lambda z: C.odd_root(z, p, "exact", 0.0), [ab], 0, 0)
        assert r2 == pytest.approx(-(p - 1) / (p * 2 ** (p - 1)) * R ** (-p) * r1w, rel=1e-13)
    # smooth: odd, R'(0) = eps^((1-p)/p)/2^(p-1), ~ exact for |w| >> eps
    eps = 0.05
    sm = lambda z: C.odd_root(z, p, "smooth", eps)
    assert D.derivative(sm, 0.0) == pytest.approx(eps ** ((1 - p) / p) / 2 ** (p - 1), rel=1e-14)
    assert sm(-0.3) == pytest.approx(-sm(0.3), rel=1e-15)
    big = 1e3 * 2 ** (p - 1)
    assert sm(big) == pytest.approx(C.odd_root(big, p, "exact", 0.0), rel=1e-5)
    # third derivative of the smooth root by differences of the dual second derivative
    z0, h = 0.013, 1e-5
    d2 = lambda z: _d(sm, [z], 0, 0)
    d3 = _d(sm, [z0], 0, 0, 0)
    assert d3 == pytest.approx((d2(z0 + h) - d2(z0 - h)) / (2 * h), rel=1e-6)
    with pytest.raises(C.SingularError):
        C.odd_root(0.0, p, "exact", 0.0)


def test_fuzzy_basis_dual_matches_numpy_reference():
    rng = np.random.default_rng(1)
    for q in (1, 2, 3):
        cen = rng.uniform(-2, 2, (4, q))
        sig = rng.uniform(0.5, 2, (4, q))
        x = rng.uniform(-2, 2, q)
        phi, jac = fuzzy_basis(x, cen, sig)
        assert np.allclose(C.fuzzy_basis_dual(list(x), cen, sig), phi, rtol=1e-14, atol=1e-16)
        for k in range(q):
            d = D.partial(lambda *xs: C.fuzzy_basis_dual(list(xs), cen, sig), list(x), k)
            assert np.allclose(d, jac[:, k], rtol=1e-12, atol=1e-15)


# =========================================================================== random configurations

def random_config(seed, n, B, fls_mode, root_mode="smooth", root_eps=0.05, a_mode="random",
                  mu=None, M_low=2, M_last=3, powers=None):
    rng = np.random.default_rng(seed)
    drawn = tuple(int(rng.choice([1, 3, 3, 5])) for _ in range(n - 1))
    powers = drawn if powers is None else tuple(powers)
    fls = []
    for q in range(1, n + 1):
        if q == n or fls_mode == "all":
            M = M_last if q == n else M_low
            fls.append((rng.uniform(-1.5, 1.5, (M, q)), rng.uniform(0.6, 2.0, (M, q))))
        else:
            fls.append(None)
    P = C.AgentParams(
        n=n, powers=powers,
        c=rng.uniform(0.5, 2.0, n), m=rng.uniform(0.2, 1.0), p=rng.uniform(0.05, 0.5),
        gamma=rng.uniform(0.2, 2.0, n), gamma_nb=rng.uniform(0.2, 2.0, n),
        chi=rng.uniform(0.05, 0.5, n), eta=rng.uniform(0.5, 1.5, n),
        eps_bar=rng.uniform(0.0, 0.3, n), kappa=rng.uniform(0.2, 1.0),
        delta=rng.uniform(0.0, 0.5), fls=tuple(fls),
        root_mode=root_mode, root_eps=root_eps, n_slots=B)
    S = C.AgentState(
        theta=[None if f is None else rng.uniform(-0.5, 0.5, f[0].shape[0]) for f in fls],
        theta_nb=[[None if fls[l] is None else rng.uniform(-0.5, 0.5, fls[l][0].shape[0])
                   for l in range(n - 1)] for _ in range(B)],
        lam=rng.uniform(0.0, 0.5, n))
    x = rng.uniform(-1, 1, n)
    x_nb = rng.uniform(-1, 1, (B, n))
    if a_mode == "random":
        a_nb = rng.uniform(0.2, 1.5, B)
    else:  # binary
        a_nb = (rng.uniform(size=B) < 0.7).astype(float)
        a_nb[0] = 1.0
    if mu is None:
        mu = float(rng.choice([0.0, 1.0, 0.7]))
    yr = rng.uniform(-1, 1, n + 1)
    return P, S, x, x_nb, a_nb, mu, yr


def fd4(f, h):
    """4-point central difference of a scalar function of s at s = 0."""
    return (-f(2 * h) + 8 * f(h) - 8 * f(-h) + f(-2 * h)) / (12 * h)


def fd_close(f, h0, want, tol, scale):
    """True if a converged 4-point difference agrees with `want`.

    First h0; if that disagrees (alpha can vary on the scale of the smoothing eps, so the
    truncation error at h0 may be too large), a sequence of decreasing steps is tried and
    the estimate where two successive steps agree best is used; it must agree with `want`
    and be converged (successive difference below the tolerance as well).
    """
    lim = tol * scale
    fd = fd4(f, h0)
    if abs(fd - want) <= lim:
        return True, fd
    hs = [h0 * 10 ** (-0.5 * j) for j in range(-2, 7)]
    vals = [fd4(f, h) for h in hs]
    diffs = [abs(vals[j + 1] - vals[j]) for j in range(len(vals) - 1)]
    j = int(np.argmin(diffs))
    best = vals[j + 1]
    return (abs(best - want) <= lim and diffs[j] <= lim), best


def check_all_partials(P, S, x, x_nb, a_nb, mu, yr, q, tol=1e-6):
    ctx = C.Context(P, a_nb, mu, yr)
    V0 = ctx.L.pack(S, x, x_nb)
    ad = C.alpha_partials(P, S, x, x_nb, a_nb, mu, yr, q)
    assert set(ad) == set(ctx.L.names)
    gmax = max(abs(v) for v in ad.values())
    worst = 0.0
    for k, name in enumerate(ctx.L.names):
        def f(s):
            V = list(V0)
            V[k] += s
            return C.alpha_of_vars(ctx, V, q)
        h = 1e-4 * max(1.0, abs(V0[k]))
        scale = max(abs(ad[name]), 1e-3 * gmax, 1e-12)
        ok, fd = fd_close(f, h, ad[name], tol, scale)
        worst = max(worst, abs(ad[name] - fd) / scale)
        assert ok, (name, ad[name], fd)
    # alpha_value is the same function
    assert C.alpha_value(P, S, x, x_nb, a_nb, mu, yr, q) == C.alpha_of_vars(ctx, V0, q)
    return worst


# (n, B, fls_mode, powers); powers None: drawn from {1, 3, 3, 5}. n = 4 is kept small
# (B = 1, M = 2 rules at the lower steps) and uses p = 3 everywhere so that the root
# is nested three deep.
PARTIAL_CASES = (
    [(n, B, fm, None) for n in (2, 3) for B in (1, 2, 3) for fm in ("last", "all")]
    + [(4, 1, "last", (3, 3, 3)), (4, 1, "all", (3, 3, 3)), (4, 1, "all", (3, 1, 3))]
)
PARTIAL_CASES = [c + (rep,) for c in PARTIAL_CASES for rep in ((0, 1) if c[0] < 4 else (0,))]


@pytest.mark.parametrize("n,B,fls_mode,powers,rep", PARTIAL_CASES)
def test_alpha_partials_match_finite_differences(n, B, fls_mode, powers, rep):
    seed = 1000 * n + 10 * B + (fls_mode == "all") + 100000 * rep
    cfg = random_config(seed, n, B, fls_mode, powers=powers)
    for q in range(1, n):
        check_all_partials(*cfg, q)


def _exact_config_away_from_zero(n, B, fls_mode, start_seed):
    """A random config whose every abar_q (q < n) has |abar_q| >= 0.3 (exact root)."""
    for seed in range(start_seed, start_seed + 500):
        cfg = random_config(seed, n, B, fls_mode, root_mode="exact", root_eps=0.0)
        try:
            r = C.reference_step(*cfg, 0.01)
        except C.SingularError:
            continue
        if np.all(np.abs(r["abar"][:n - 1]) >= 0.3) and np.all(np.abs(r["abar"]) < 50):
            return cfg
    raise RuntimeError("no suitable configuration")


@pytest.mark.parametrize("n,B,fls_mode", [(2, 2, "last"), (3, 2, "all"), (3, 1, "last")])
def test_alpha_partials_exact_root(n, B, fls_mode):
    cfg = _exact_config_away_from_zero(n, B, fls_mode, 77 + n + B)
    for q in range(1, n):
        check_all_partials(*cfg, q)


def test_reference_polynomial_derivatives():
    # y_r(t) is the degree-n Taylor polynomial: its k-th t-derivative at 0 is yr[k]
    P = random_config(3, 3, 1, "last")[0]
    yr = [0.3, -1.1, 0.7, 2.5]
    ctx = C.Context(P, [1.0], 1.0, yr)
    for k in range(4):
        assert ctx.yref(0.0, k) == yr[k]
        d = _d(lambda t: ctx.yref(t, 0), [0.4], *([0] * k))
        assert d == pytest.approx(ctx.yref(0.4, k), rel=1e-14)
    assert ctx.yref(0.4, 0) == pytest.approx(0.3 - 1.1 * 0.4 + 0.7 * 0.16 / 2 + 2.5 * 0.064 / 6,
                                             rel=1e-15)


def test_exact_root_singular_raises():
    P, S, x, x_nb, a_nb, mu, yr = random_config(5, 2, 1, "last", root_mode="exact", root_eps=0.0,
                                                mu=1.0)
    x_nb = x_nb.copy()
    x_nb[0, 0] = x[0]
    yr = yr.copy()
    yr[0], yr[1] = x[0], 0.0  # e_1 = 0 and dy_r = 0, no theta_1: abar_1 = 0
    with pytest.raises(C.SingularError):
        C.reference_step(P, S, x, x_nb, a_nb, mu, yr, 0.01)


# =========================================================================== K_q along the vector field

def velocity(ctx, V, q, scale_nb_by_a):
    """The velocity field K_q is the directional derivative along (stage-q tuning functions).

    own x_l: x_{l+1}^{p_l} + theta_l^T phi_l(x_1..x_l)   (no unknown f, no d)
    nb x_{b,l}: x_{b,l+1}^{p_l} + theta_{b,l}^T phi_l(x_{b,1..l})
    lam_l: lamdot_l;  theta_l: gamma_l phi_l omega_l^{(q)};
    theta_{b,l}: gamma_nb_l phi_l(x_b) omega_{b,l}^{(q)};  t: 1.
    With scale_nb_by_a the neighbour directions are multiplied by a_b (the literal
    docs formula for K_q carries a factor a_b on both neighbour groups).
    """
    P, L = ctx.P, ctx.L
    st = C.stage_values(ctx, V, q)
    vel = [0.0] * len(V)

    def basis(xs, l):
        cen, sig = P.fls[l - 1]
        return fuzzy_basis(np.array(xs), cen, sig)[0]

    for l in range(1, P.n):
        xs = [V[L.x[k]] for k in range(1, l + 1)]
        v = V[L.x[l + 1]] ** P.powers[l - 1]
        if P.fls[l - 1] is not None:
            v += float(np.dot([V[i] for i in L.th[l]], basis(xs, l)))
        vel[L.x[l]] = v
        for b in range(P.n_slots):
            xs = [V[L.xb[(b, k)]] for k in range(1, l + 1)]
            v = V[L.xb[(b, l + 1)]] ** P.powers[l - 1]
            if P.fls[l - 1] is not None:
                v += float(np.dot([V[i] for i in L.thb[(b, l)]], basis(xs, l)))
            vel[L.xb[(b, l)]] = v * (ctx.a[b] if scale_nb_by_a else 1.0)
    for l in range(1, q):
        vel[L.lam[l]] = st[l]["lamdot"]
        if P.fls[l - 1] is not None:
            ph = basis([V[L.x[k]] for k in range(1, l + 1)], l)
            for w, i in enumerate(L.th[l]):
                vel[i] = P.gamma[l - 1] * ph[w] * st[q]["omega"][l]
            for b in range(P.n_slots):
                ph = basis([V[L.xb[(b, k)]] for k in range(1, l + 1)], l)
                for w, i in enumerate(L.thb[(b, l)]):
                    vel[i] = (P.gamma_nb[l - 1] * ph[w] * st[q]["omega_nb"][(b, l)]
                              * (ctx.a[b] if scale_nb_by_a else 1.0))
    vel[L.t] = 1.0
    return vel, st[q]["K"]


def check_K(P, S, x, x_nb, a_nb, mu, yr, scale_nb_by_a, tol=1e-7):
    ctx = C.Context(P, a_nb, mu, yr)
    V0 = ctx.L.pack(S, x, x_nb)
    for q in range(2, P.n + 1):
        vel, K = velocity(ctx, V0, q, scale_nb_by_a)
        vmax = max(abs(v) for v in vel)
        h = 1e-4 / max(1.0, vmax)
        # scale: the size of the individual contributions to K
        ad = C.alpha_partials(P, S, x, x_nb, a_nb, mu, yr, q - 1)
        scale = sum(abs(ad[nm] * vel[i]) for i, nm in enumerate(ctx.L.names))
        ok, dadt = fd_close(
            lambda s: C.alpha_of_vars(ctx, [v + s * dv for v, dv in zip(V0, vel)], q - 1),
            h, K, tol, max(abs(K), scale, 1e-3))
        assert ok, (q, K, dadt)
        assert K == pytest.approx(C.K_value(P, S, x, x_nb, a_nb, mu, yr, q), rel=1e-15)


K_CASES = (
    [(n, B, fm, None) for n in (2, 3) for B in (1, 2, 3) for fm in ("last", "all")]
    + [(4, 1, "last", (3, 3, 3)), (4, 1, "all", (3, 3, 3))]
)


@pytest.mark.parametrize("n,B,fls_mode,powers", K_CASES)
def test_K_is_time_derivative_along_true_field(n, B, fls_mode, powers):
    # Binary edge weights (as in the paper): K_q = d alpha_{q-1}/dt along the
    # unscaled neighbour dynamics.
    cfg = random_config(500 + 17 * n + B + (fls_mode == "all"), n, B, fls_mode, a_mode="binary",
                        powers=powers)
    check_K(*cfg, scale_nb_by_a=False)


@pytest.mark.parametrize("n,B,fls_mode", [(2, 2, "last"), (3, 2, "all")])
def test_K_with_fractional_weights_is_the_true_derivative(n, B, fls_mode):
    # With weights a_b not in {0, 1}, K_q is still d alpha_{q-1}/dt along the true
    # neighbour dynamics (docs/controller.md: the a_b inside d alpha / d x_b is
    # not applied a second time), and not the a_b-scaled derivative.
    cfg = random_config(900 + n + B, n, B, fls_mode, a_mode="random")
    check_K(*cfg, scale_nb_by_a=False)
    with pytest.raises(AssertionError):
        check_K(*cfg, scale_nb_by_a=True)


# =========================================================================== step bookkeeping

def test_step_outputs_consistent():
    cfg = random_config(4242, 3, 2, "all")
    P, S, x, x_nb, a_nb, mu, yr = cfg
    dt = 0.01
    r = C.reference_step(*cfg, dt)
    n = P.n
    ctx = C.Context(P, a_nb, mu, yr)
    V0 = ctx.L.pack(S, x, x_nb)
    for q in range(1, n):
        assert r["alpha"][q - 1] == C.odd_root(r["abar"][q - 1], P.powers[q - 1], P.root_mode,
                                               P.root_eps)
        assert r["alpha"][q - 1] == C.alpha_value(*cfg, q)
        assert r["e"][q] == pytest.approx(x[q] - r["alpha"][q - 1], rel=1e-15, abs=1e-15)
    en, An = r["e"][-1], r["abar"][-1]
    v = P.m * en - An
    assert r["v"] == v
    assert r["u"] == pytest.approx(-en * v * v / ((1 - P.delta) * math.sqrt(en**2 * v**2 + P.p**2)),
                                   rel=1e-15)
    assert r["u"] * en <= 0
    # Euler laws
    new = r["state"]
    assert np.array_equal(new.lam, S.lam + dt * r["lamdot"])
    for l in range(n):
        assert np.array_equal(new.theta[l], S.theta[l] + dt * r["theta_dot"][l])
    for b in range(P.n_slots):
        for l in range(n - 1):
            assert np.array_equal(new.theta_nb[b][l], S.theta_nb[b][l] + dt * r["theta_nb_dot"][b][l])
    # omega^{(n)}_l = e_l - sum_{s=l}^{n-1} d alpha_s / d x_l e_{s+1}   (paper (53)-(54))
    for l in range(1, n + 1):
        om = r["e"][l - 1]
        for s in range(l, n):
            om -= C.alpha_partials(*cfg, s)[("x", l)] * r["e"][s]
        phi = fuzzy_basis(x[:l], *P.fls[l - 1])[0]
        assert np.allclose(r["theta_dot"][l - 1], P.gamma[l - 1] * phi * om, rtol=1e-12, atol=1e-15)
    for b in range(P.n_slots):
        for l in range(1, n):
            om = 0.0
            for s in range(l, n):
                om -= C.alpha_partials(*cfg, s)[("xb", b, l)] * r["e"][s]
            phi = fuzzy_basis(x_nb[b, :l], *P.fls[l - 1])[0]
            assert np.allclose(r["theta_nb_dot"][b][l - 1], P.gamma_nb[l - 1] * phi * om,
                               rtol=1e-12, atol=1e-15)
    # C_3 is present (a basis exists at step 1 and q = 3) and phi_q >= 1
    assert r["C"][1] != 0.0 and r["C"][0] == 0.0
    assert np.all(r["phi"] >= 1.0)


def _abar_from_components(cfg, r):
    """phi_{q-1}, C_q and Abar_q (q = 2..n) recomputed from the top-level partials of the
    alpha_s (alpha_partials) and the step outputs, formula by formula."""
    P, S, x, x_nb, a_nb, mu, yr = cfg
    n, B = P.n, P.n_slots
    e = r["e"]
    grads = {s: C.alpha_partials(*cfg, s) for s in range(1, n)}
    out = []
    for q in range(2, n + 1):
        gq = grads[q - 1]
        phi = math.sqrt(1 + sum(gq[("x", l)] ** 2 for l in range(1, q))
                        + sum(gq[("xb", b, l)] ** 2 for b in range(B) for l in range(1, q)))
        Cq = 0.0
        for l in range(1, q - 1):
            if P.fls[l - 1] is None:
                continue
            ph = fuzzy_basis(x[:l], *P.fls[l - 1])[0]
            for r_ in range(l, q - 1):
                dth = sum(grads[r_][("theta", l, w)] * P.gamma[l - 1] * ph[w] for w in range(len(ph)))
                Cq -= e[r_] * dth * gq[("x", l)]
        for b in range(B):
            for l in range(1, q - 2):
                if P.fls[l - 1] is None:
                    continue
                ph = fuzzy_basis(x_nb[b, :l], *P.fls[l - 1])[0]
                for r_ in range(l + 1, q - 1):
                    dth = sum(grads[r_][("theta_nb", b, l, w)] * P.gamma_nb[l - 1] * ph[w]
                              for w in range(len(ph)))
                    Cq -= e[r_] * dth * gq[("xb", b, l)]
        kq = (q - 1) * sum(a_nb) + q
        beta = max(P.eps_bar[:q])
        pp = P.powers[q - 2]
        eq = e[q - 1]
        Sq = math.sqrt(eq**2 * phi**2 + P.eta[q - 1] ** 2)
        th = 0.0
        if P.fls[q - 1] is not None:
            th = float(np.dot(S.theta[q - 1], fuzzy_basis(x[:q], *P.fls[q - 1])[0]))
        A = (-P.c[q - 1] * eq - 2 ** (pp - 1) * e[q - 2] * eq ** (pp - 1) - th + r["K"][q - 2] + Cq
             - kq * eq * phi**2 * S.lam[q - 1] / Sq
             - kq * beta * phi * math.tanh(kq * beta * phi * eq / P.kappa))
        lamdot = P.chi[q - 1] * eq**2 * phi**2 / Sq
        out.append((phi, Cq, A, lamdot))
    return out


@pytest.mark.parametrize("n,B,seed", [(3, 2, 11), (4, 1, 12), (4, 2, 13)])
def test_abar_C_phi_from_components(n, B, seed):
    cfg = random_config(seed, n, B, "all", powers=(3,) * (n - 1), M_low=2, M_last=2)
    r = C.reference_step(*cfg, 0.01)
    for q, (phi, Cq, A, lamdot) in enumerate(_abar_from_components(cfg, r), start=2):
        sc = abs(r["K"][q - 2]) + abs(A) + 1.0
        assert r["phi"][q - 2] == pytest.approx(phi, rel=1e-12)
        assert abs(r["C"][q - 2] - Cq) <= 1e-12 * (abs(Cq) + sc)
        assert abs(r["abar"][q - 1] - A) <= 1e-12 * sc
        assert r["lamdot"][q - 1] == pytest.approx(lamdot, rel=1e-12)
        if q >= 3:
            assert Cq != 0.0


# =========================================================================== Example 1 by hand

PAPER_CENTRES = np.array([2.0, 1.0, 0.0, -1.0, -2.0])


def example1_params(n_slots=2):
    cen = np.repeat(PAPER_CENTRES[:, None], 2, axis=1)
    return C.AgentParams(
        n=2, powers=(3,), c=(0.15, 0.05), m=0.5, p=0.1, gamma=(3.0, 3.0), gamma_nb=(3.0, 3.0),
        chi=(0.01, 0.01), eta=(1.0, 1.0), eps_bar=(0.01, 0.01), kappa=0.01, delta=0.1,
        fls=(None, (cen, np.full((5, 2), 2.0))), root_mode="exact", n_slots=n_slots)


def example1_by_hand(x, xj, a, mu, yr, lam, theta2, c=(0.15, 0.05), m=0.5, p=0.1, eta=(1.0, 1.0),
                     chi=(0.01, 0.01), eb=0.01, kappa=0.01, delta=0.1, gamma2=3.0):
    """spec section 3, n = 2, p = 3, only theta_2. Returns (u, lamdot, theta2dot, e, phi1, K2)."""
    abar_a = sum(a)
    y, yd, ydd = yr
    e1 = sum(aj * (x[0] - xx[0]) for aj, xx in zip(a, xj)) + mu * (x[0] - y)
    s1 = math.sqrt(e1**2 + eta[0] ** 2)
    ab1 = -c[0] * e1 + mu * yd - lam[0] * e1 / s1 - eb * math.tanh(e1 * eb / kappa)
    a1 = float(np.cbrt(ab1 / 4))
    e2 = x[1] - a1
    g = -c[0] - lam[0] * eta[0] ** 2 / s1**3 - (eb**2 / kappa) / math.cosh(e1 * eb / kappa) ** 2
    Rp = 1 / (12 * a1**2)
    dx1 = Rp * g * (abar_a + mu)
    dxj = [-aj * Rp * g for aj in a]
    dlam = -Rp * e1 / s1
    dy = -mu * Rp * g
    dyd = mu * Rp
    lamdot1 = chi[0] * e1**2 / s1
    phi1 = math.sqrt(1 + dx1**2 + sum(aj * d**2 for aj, d in zip(a, dxj)))
    K2 = (dx1 * x[1] ** 3 + sum(aj * d * xx[1] ** 3 for aj, d, xx in zip(a, dxj, xj))
          + dlam * lamdot1 + mu * (dy * yd + dyd * ydd))
    S2 = math.sqrt(e2**2 * phi1**2 + eta[1] ** 2)
    mus = np.exp(-((x[0] - PAPER_CENTRES) ** 2 + (x[1] - PAPER_CENTRES) ** 2) / 8)
    fi2 = mus / mus.sum()
    k2 = abar_a + 2
    b1 = eb
    v = ((c[1] + m) * e2 + 4 * e1 * e2**2 + float(np.dot(theta2, fi2)) - K2
         + k2 * e2 * phi1**2 * lam[1] / S2 + k2 * b1 * phi1 * math.tanh(k2 * e2 * b1 * phi1 / kappa))
    u = -e2 * v**2 / ((1 - delta) * math.sqrt(e2**2 * v**2 + p**2))
    lamdot2 = chi[1] * e2**2 * phi1**2 / S2
    return u, np.array([lamdot1, lamdot2]), gamma2 * fi2 * e2, np.array([e1, e2]), phi1, K2


EX1_AGENTS = [  # (own x, neighbours' x, mu, lam0): paper Example 1 initial data, agents 1..3
    ([0.6, 0.45], [[0.65, 0.6], [0.75, 0.6]], 1.0, [0.0, 0.2]),
    ([0.65, 0.6], [[0.6, 0.45], [0.75, 0.6]], 0.0, [0.0, 0.2]),
    ([0.75, 0.6], [[0.6, 0.45], [0.65, 0.6]], 0.0, [0.2, 0.2]),
]


@pytest.mark.parametrize("agent", [0, 1, 2])
@pytest.mark.parametrize("yr", [[2.0, 0.0, 0.0], [2.0, 0.3, -0.2]])
def test_example1_matches_hand_computation(agent, yr):
    x, xj, mu, lam0 = EX1_AGENTS[agent]
    P = example1_params()
    S = C.AgentState.initial(P, theta0=0.2, lam0=lam0)
    r = C.reference_step(P, S, x, xj, [1.0, 1.0], mu, yr, 0.01)
    u, lamdot, th2dot, e, phi1, K2 = example1_by_hand(x, xj, [1.0, 1.0], mu, yr, lam0,
                                                      np.full(5, 0.2))
    assert r["u"] == pytest.approx(u, rel=1e-12, abs=1e-15)
    assert np.allclose(r["e"], e, rtol=1e-13, atol=1e-15)
    assert r["phi"][0] == pytest.approx(phi1, rel=1e-13)
    assert r["K"][0] == pytest.approx(K2, rel=1e-12)
    assert np.allclose(r["lamdot"], lamdot, rtol=1e-12, atol=1e-18)
    assert r["theta_dot"][0] is None
    assert np.allclose(r["theta_dot"][1], th2dot, rtol=1e-12, atol=1e-18)
    assert r["theta_nb_dot"] == [[None], [None]]


def test_n1_by_hand():
    # n = 1: Abar_1 = abar_1, v = m e_1 - abar_1.
    cen = np.array([[1.0], [-0.5]])
    P = C.AgentParams(n=1, powers=(), c=(0.7,), m=0.4, p=0.2, gamma=(1.5,), gamma_nb=(1.0,),
                      chi=(0.3,), eta=(0.8,), eps_bar=(0.2,), kappa=0.5, delta=0.2,
                      fls=((cen, np.array([[0.9], [1.3]])),), n_slots=2)
    S = C.AgentState(theta=[np.array([0.3, -0.1])], theta_nb=[[], []], lam=np.array([0.25]))
    x, x_nb, a, mu, yr = [0.4], [[0.1], [-0.3]], [0.5, 1.2], 1.0, [0.2, 0.35]
    r = C.reference_step(P, S, x, x_nb, a, mu, yr, 0.02)
    e1 = 0.5 * (0.4 - 0.1) + 1.2 * (0.4 + 0.3) + (0.4 - 0.2)
    s1 = math.sqrt(e1**2 + 0.64)
    mus = np.exp(-np.array([(0.4 - 1.0) ** 2 / (2 * 0.81), (0.4 + 0.5) ** 2 / (2 * 1.69)]))
    fi = mus / mus.sum()
    ab = -0.7 * e1 - float(np.dot([0.3, -0.1], fi)) + 0.35 - 0.25 * e1 / s1 - 0.2 * math.tanh(0.2 * e1 / 0.5)
    v = 0.4 * e1 - ab
    u = -e1 * v**2 / (0.8 * math.sqrt(e1**2 * v**2 + 0.04))
    assert r["u"] == pytest.approx(u, rel=1e-13)
    assert r["lamdot"][0] == pytest.approx(0.3 * e1**2 / s1, rel=1e-14)
    assert np.allclose(r["theta_dot"][0], 1.5 * fi * e1, rtol=1e-14)
    assert len(r["alpha"]) == 0 and len(r["K"]) == 0
