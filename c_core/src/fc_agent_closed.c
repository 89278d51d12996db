/* fc_agent_closed.c - the design with its derivatives written out by the chain
 * rule, for every configuration without a fuzzy basis before step n (n <= 4):
 * both paper examples and order4-ring (docs/controller.md, "Two kernels").
 *
 * Without such a basis the stages see the states only through a few reduced
 * variables. With A = sum_b a_b + mu and pi(x) = p1 x^(p1-1):
 *   e_1    = sum_b a_b (x_1 - x_{b,1}) + mu (x_1 - y_r(t))
 *   eps2   = A x_2^p1 - sum_b a_b x_{b,2}^p1 - mu y_r'        (e_1' along the known flow)
 *   eps3   = A pi(x_2) x_3^p2 - sum_b a_b pi(x_{b,2}) x_{b,3}^p2 - mu y_r''   (eps2')
 *   H_2    = sum_b a_b^2 pi(x_{b,2})^2                        (in varphi_2^2)
 * alpha_1 is a function of z1 = (e_1, lambda_1, t), in which the reference enters
 * alphabar_1 only through mu y_r'(t); alpha_2 of z2 = (z1, x_2, eps2, lambda_2);
 * alpha_3 of z3 = (z2, x_3, eps3, H_2, lambda_3). K_q is alpha_{q-1}' along the
 * known flow of these variables, varphi_{q-1}^2 a quadratic form in their partials.
 * Stage q needs alpha_{q-1} to order n - q + 1: alpha_1 to order n - 1 by hand
 * (Faa di Bruno through the odd root), alpha_2 to order n - 2 by the chain rule
 * from the partials of Abar_2 in what it depends on (K_2 and e_1 linearly, e_2 and
 * varphi_1^2 through the robust terms, differentiated by hand to second order),
 * for n = 4 only along the two directions stage 3 needs; alpha_3 to order 1. The
 * last stage maps the gradient of alpha_{n-1} back to the raw states.
 *
 * The step is a chain of libm calls (a tanh per stage, a cbrt per root of power
 * 3) with square roots and divisions between. The code issues each call as soon
 * as its argument is known and puts the work that does not wait for it after the
 * call, where it runs while the call is in flight (docs/performance.md).
 *
 * The jets kernel (fc_agent_jets.c) computes the same numbers the general way and
 * is the oracle this file is tested against (tests/test_kernels.py). */
#include "fc_agent_kernel.h"
#include "fc_math.h"

/* the reduced variables; z1 = the first 3, z2 = the first 6 */
enum { Z_E, Z_L1, Z_T, Z_X2, Z_E2, Z_L2, Z_X3, Z_E3, Z_H, Z_L3, NZ };

/* x^k for k >= 0 by repeated multiplication (x^0 = 1); the powers of the shipped
 * scenarios (1, 3 and their neighbours 0, 2) without a jump table */
static inline fc_real powi(fc_real x, int k)
{
    if (k <= 1)
        return k == 1 ? x : FC_R(1);
    fc_real r = x * x;
    for (k -= 2; k > 0; k--)
        r *= x;
    return r;
}

/* x^p and its first two derivatives, p odd >= 1 */
typedef struct {
    fc_real f, d1, d2;
} powd;

static inline powd pow_derivs(fc_real x, int p)
{
    powd r;
    if (p == 1) {
        r.f = x;
        r.d1 = FC_R(1);
        r.d2 = FC_R(0);
        return r;
    }
    const fc_real m2 = powi(x, p - 2), m1 = m2 * x;
    r.f = m1 * x;
    r.d1 = (fc_real)p * m1;
    r.d2 = (fc_real)(p * (p - 1)) * m2;
    return r;
}

/* -2^(p-1) e_prev e^(p-1) of Abar_q (p = p_{q-1}) and its partials in (e_prev, e) */
typedef struct {
    fc_real v, d1, d2, d12, d22;
} coupling;

static inline coupling couple(int p, fc_real e_prev, fc_real e, int order)
{
    coupling m;
    const fc_real k = -(fc_real)(1L << (p - 1));
    if (p == 1) {
        m.v = k * e_prev;
        m.d1 = k;
        m.d2 = m.d12 = m.d22 = FC_R(0);
        return m;
    }
    const fc_real q3 = (order >= 2 && p >= 3) ? powi(e, p - 3) : FC_R(0);
    const fc_real q2 = (p >= 3) ? ((order >= 2) ? q3 * e : powi(e, p - 2)) : FC_R(0);
    const fc_real q1 = q2 * e;
    m.v = k * e_prev * q1;
    m.d1 = k * q1;
    m.d2 = k * (fc_real)(p - 1) * e_prev * q2;
    m.d12 = k * (fc_real)(p - 1) * q2;
    m.d22 = k * (fc_real)((p - 1) * (p - 2)) * e_prev * q3;
    return m;
}

/* ------------------------------------------------------------ robust terms */

/* Stage s + 1 >= 2 as a function of e = e_q and P = varphi_{q-1}^2 (the design's,
 * before the cap varphi_c = varphi / (1 + varphi / phi_max)), with V = varphi_c^2:
 *   W   = -c_q e - k beta varphi_c tanh(k beta varphi_c e / kappa) - lambda_q L
 *   L   = k e V / S,  S = sqrt(e^2 V + eta_q^2)      (-d Abar_q / d lambda_q)
 *   ld  = chi_q e^2 V / S                           (lambda_dot_q)
 * and their partials in (e, P) up to `order` (W: 2, L and ld: 1). */
typedef struct {
    fc_real phi;                           /* the design's varphi */
    fc_real W, W_e, W_P, W_ee, W_eP, W_PP;
    fc_real L, L_e, L_P;
    fc_real ld, ld_e, ld_P;
    /* what the derivative parts need of robust_value and robust_d1 */
    fc_real e, t, v, iS, th, kq, kb, u, eta2, lam, iS3, sg, id, iphi, V_P, v_P, L_V, T_v;
} robust;

/* W, L, ld and varphi. The tanh call comes as early as its argument allows: the
 * step is a chain of such calls, and what does not depend on this one can run
 * while it does (the callers place it after). */
static inline void robust_value(const fc_agent *a, int s, fc_real kq, fc_real e, fc_real P, robust *r)
{
    const fc_agent_config *c = &a->cfg;
    /* the chain to W is short: t = 1 + varphi / phi_max (1 without the cap),
     * v = varphi_c = varphi / t, S t = sqrt(e^2 P + eta^2 t^2) from varphi directly */
    const fc_real phi = FC_SQRT(P), rc = a->inv_phi_max;
    fc_real t = FC_R(1), v = phi;
    if (rc > FC_R(0)) {
        t += phi * rc;
        v = phi / t;
    }
    const fc_real kb = kq * a->beta[s], u = kb * a->inv_kappa;
    const fc_real th = FC_TANH((u * e) * v); /* v is the last to be known */
    const fc_real eta2 = c->eta[s] * c->eta[s];
    const fc_real iS = t / FC_SQRT(e * e * P + eta2 * t * t), V = v * v, lam = a->lambda[s];
    const fc_real L = kq * e * V * iS;
    r->phi = phi;
    r->L = L;
    r->ld = c->chi[s] * e * e * V * iS;
    r->W = (-c->c[s] * e - lam * L) - kb * v * th; /* th last */
    r->e = e;
    r->t = t;
    r->v = v;
    r->iS = iS;
    r->th = th;
    r->kq = kq;
    r->kb = kb;
    r->u = u;
    r->eta2 = eta2;
    r->lam = lam;
}

/* the first partials of W, L and ld in (e, P) */
static inline void robust_d1(const fc_agent *a, int s, robust *r)
{
    const fc_agent_config *c = &a->cfg;
    const fc_real e = r->e, t = r->t, v = r->v, iS = r->iS, th = r->th, kq = r->kq, kb = r->kb, u = r->u;
    const fc_real eta2 = r->eta2, lam = r->lam, rc = a->inv_phi_max;
    const fc_real V = v * v, ee = e * e, eeV = ee * V;
    /* in (e, V) for L and ld, in (e, v) for the tanh term T = k beta v tanh(u v e);
     * P -> v -> V: dV/dP = id^3, dv/dP = id^2 / (2 varphi), id = 1 / t */
    const fc_real iS3 = iS * iS * iS, sg = FC_R(1) - th * th;
    const fc_real id = rc > FC_R(0) ? FC_R(1) / t : FC_R(1), iphi = FC_R(1) / r->phi;
    const fc_real V_P = id * id * id, v_P = FC_R(0.5) * id * id * iphi;
    const fc_real L_e = kq * V * eta2 * iS3;
    const fc_real L_V = FC_R(0.5) * kq * e * (eeV + FC_R(2) * eta2) * iS3;
    const fc_real T_e = kb * u * V * sg;
    const fc_real T_v = kb * (th + u * v * e * sg);
    r->W_e = -c->c[s] - T_e - lam * L_e;
    r->W_P = -T_v * v_P - lam * L_V * V_P;
    r->L_e = L_e;
    r->L_P = L_V * V_P;
    r->ld_e = c->chi[s] * e * V * (eeV + FC_R(2) * eta2) * iS3;
    r->ld_P = c->chi[s] * ee * (FC_R(0.5) * eeV + eta2) * iS3 * V_P;
    r->iS3 = iS3;
    r->sg = sg;
    r->id = id;
    r->iphi = iphi;
    r->V_P = V_P;
    r->v_P = v_P;
    r->L_V = L_V;
    r->T_v = T_v;
}

/* the second partials of W in (e, P), after robust_d1 */
static inline void robust_d2(const fc_agent *a, robust *r)
{
    const fc_real e = r->e, v = r->v, iS = r->iS, th = r->th, kq = r->kq, kb = r->kb, u = r->u;
    const fc_real eta2 = r->eta2, lam = r->lam, rc = a->inv_phi_max, sg = r->sg, id = r->id, iphi = r->iphi;
    const fc_real V_P = r->V_P, v_P = r->v_P, V = v * v, ee = e * e, eeV = ee * V;
    const fc_real iS5 = r->iS3 * iS * iS, tsg = th * sg, uu = u * u;
    const fc_real L_ee = FC_R(-3) * kq * V * V * eta2 * e * iS5;
    const fc_real L_eV = kq * eta2 * (eta2 - FC_R(0.5) * eeV) * iS5;
    const fc_real L_VV = FC_R(-0.25) * kq * ee * e * (eeV + FC_R(4) * eta2) * iS5;
    const fc_real T_ee = FC_R(-2) * kb * uu * V * v * tsg;
    const fc_real T_ev = FC_R(2) * kb * (sg * u * v - tsg * uu * V * e);
    const fc_real T_vv = FC_R(2) * kb * (sg * u * e - v * tsg * uu * ee);
    /* d2V/dP2 = -3 id^4 / (2 varphi phi_max); d2v/dP2 = -id^3 (1 + 3 varphi / phi_max) / (4 varphi^3) */
    const fc_real V_PP = FC_R(-1.5) * rc * V_P * id * iphi;
    const fc_real v_PP = FC_R(-0.25) * V_P * (FC_R(1) + FC_R(3) * r->phi * rc) * iphi * iphi * iphi;
    r->W_ee = -T_ee - lam * L_ee;
    r->W_eP = -T_ev * v_P - lam * L_eV * V_P;
    r->W_PP = -(T_vv * v_P * v_P + r->T_v * v_PP) - lam * (L_VV * V_P * V_P + r->L_V * V_PP);
}

static inline void robust_terms(const fc_agent *a, int s, fc_real kq, fc_real e, fc_real P, int order,
                                robust *r)
{
    robust_value(a, s, kq, e, P, r);
    if (order >= 1)
        robust_d1(a, s, r);
    if (order >= 2)
        robust_d2(a, r);
}

/* The last step's basis: theta_s^T phi(x_1..x_{s+1}) with phi = w / sum(w),
 * w_r = exp(lowest - z_r) (fc_fuzzy_eval's arithmetic, without its argument checks,
 * done by eval). w stays unnormalised: the rates use phi_r = scale w_r. */
typedef struct {
    fc_real F, scale, w[FC_MAX_RULES];
} basis;

/* z_r = sum_k (x_k - c_rk)^2 / (2 sigma_rk^2) over the first NI inputs of every rule
 * (NI = s + 1 <= FC_MAX_ORDER <= 4, a constant at each call); returns the lowest.
 * NI = 4 as a loop, which gcc -O2 unrolls and vectorises in pairs; below, the sum
 * written out (as a loop gcc left it rolled for NI = 3), from its first term:
 * what 0 + term gives for a term >= 0. */
static inline fc_real basis_exponents(const fc_fuzzy *f, const fc_real *x, int NI, fc_real *z)
{
    fc_real lowest = FC_REAL_MAX;
    for (int r = 0; r < f->n_rules; r++) {
        const fc_real *cw = f->centre[r], *hw = f->half_inv_var[r];
        fc_real zr;
        if (NI >= 4) {
            zr = FC_R(0);
            for (int k = 0; k < NI; k++) {
                const fc_real d = x[k] - cw[k];
                zr += d * d * hw[k];
            }
        } else {
            fc_real d = x[0] - cw[0];
            zr = d * d * hw[0];
            if (NI > 1) {
                d = x[1] - cw[1];
                zr += d * d * hw[1];
            }
            if (NI > 2) {
                d = x[2] - cw[2];
                zr += d * d * hw[2];
            }
        }
        z[r] = zr;
        lowest = zr < lowest ? zr : lowest;
    }
    return lowest;
}

static fc_status basis_eval(const fc_agent *a, int s, const fc_real *x, basis *bs)
{
    bs->F = FC_R(0);
    if (!a->cfg.has_fls[s])
        return FC_OK;
    const fc_fuzzy *f = &a->cfg.fls[s];
    const int M = f->n_rules;
    fc_real lowest;
    switch (s) {
    case 0: lowest = basis_exponents(f, x, 1, bs->w); break;
    case 1: lowest = basis_exponents(f, x, 2, bs->w); break;
    case 2: lowest = basis_exponents(f, x, 3, bs->w); break;
    default: lowest = basis_exponents(f, x, 4, bs->w); break;
    }
    if (!(lowest <= FC_REAL_MAX)) /* every (x - c)^2 overflowed */
        return FC_E_FUZZY_OVERFLOW;
    for (int r = 0; r < M; r++) /* nothing else live across the calls */
        bs->w[r] = FC_EXP(lowest - bs->w[r]); /* 0 for a rule whose exponent overflowed */
    fc_real sum = FC_R(0), acc = FC_R(0);
    for (int r = 0; r < M; r++) {
        sum += bs->w[r];
        acc += a->theta[s][r] * bs->w[r];
    }
    bs->scale = FC_R(1) / sum;
    bs->F = acc * bs->scale;
    return FC_OK;
}

/* theta_dot_s = gamma_s phi e_s = k w; returns k (0 without a basis). Every
 * theta_dot_s is finite iff k is: w is in [0, 1], and 1 at the lowest exponent. */
static fc_real basis_rates(const fc_agent *a, int s, const basis *bs, fc_real e, fc_agent_output *out)
{
    if (!a->cfg.has_fls[s])
        return FC_R(0);
    const int M = a->cfg.fls[s].n_rules;
    const fc_real k = a->cfg.gamma[s] * e * bs->scale;
    fc_real *td = out->theta_dot[s];
    for (int r = 0; r < M; r++)
        td[r] = k * bs->w[r];
    return k;
}

/* The end of every path, with n a constant at each call (the loops unrolled):
 * 0 past the order in the per-step arrays (fc_agent_eval leaves that to the
 * kernel), then u, every lambda_dot and k of basis_rates finite: r * 0 is 0
 * exactly when r is (the other rates are those of bases the closed form excludes) */
static inline fc_status finish(fc_agent_output *out, int n, fc_real k)
{
    for (int l = n - 1; l < FC_MAX_ORDER; l++)
        out->alpha[l] = out->phi[l] = out->known[l] = FC_R(0);
    for (int l = n; l < FC_MAX_ORDER; l++)
        out->e[l] = out->abar[l] = out->lambda_dot[l] = FC_R(0);
    fc_real z = k * FC_R(0) + out->u * FC_R(0);
    for (int l = 0; l < n; l++)
        z += out->lambda_dot[l] * FC_R(0);
    return z == FC_R(0) ? FC_OK : FC_E_NONFINITE_RESULT;
}

/* after the last stage's robust terms r (s = n - 1 >= 1): u and the basis' rates;
 * returns k of basis_rates */
static inline fc_real last_stage_rest(const fc_agent *a, int s, const robust *r, const basis *bs,
                                      fc_real known, fc_real e_prev, fc_agent_output *out)
{
    const fc_agent_config *c = &a->cfg;
    const fc_real e = r->e;
    const fc_real k = basis_rates(a, s, bs, e, out); /* while the tanh is in */
    const coupling m = couple(c->power[s - 1], e_prev, e, 0);
    const fc_real ab = known - bs->F + r->W + m.v;
    out->phi[s - 1] = r->phi;
    out->known[s - 1] = known;
    out->e[s] = e;
    out->abar[s] = ab;
    out->lambda_dot[s] = r->ld;
    fc_control_law(c, e, ab, out);
    return k;
}

/* the last stage s = n - 1 >= 1 on scalars, then u and the basis' rates; returns k
 * of basis_rates */
static fc_real last_stage(const fc_agent *a, fc_real abar_sum, fc_real e, fc_real e_prev, fc_real known,
                          fc_real P, const basis *bs, fc_agent_output *out)
{
    const int s = a->cfg.order - 1;
    robust r;
    robust_value(a, s, fc_stage_gain(s, abar_sum), e, P, &r);
    return last_stage_rest(a, s, &r, bs, known, e_prev, out);
}

#if FC_MAX_ORDER >= 4
/* the same with the basis evaluated here, at x, after the stage's tanh is called
 * (order4-ring's path, linear4: measured, the tail after its last tanh has room for
 * the basis; n = 2 and 3 evaluate it in an earlier shadow, and at n = 2 this placement
 * measured 34 % slower); k of basis_rates in *k */
static fc_status last_stage_basis(const fc_agent *a, const fc_real *x, fc_real abar_sum, fc_real e,
                                  fc_real e_prev, fc_real known, fc_real P, fc_real *k, fc_agent_output *out)
{
    const int s = a->cfg.order - 1;
    robust r;
    basis bs;
    robust_value(a, s, fc_stage_gain(s, abar_sum), e, P, &r);
    const fc_status st = basis_eval(a, s, x, &bs); /* while the tanh is in */
    if (st != FC_OK)
        return st;
    *k = last_stage_rest(a, s, &r, &bs, known, e_prev, out);
    return FC_OK;
}
#endif

/* ------------------------------------------------------------ stage 1 */

/* alpha_1 and its partials in z1 = (e_1, lambda_1, t), and lambda_dot_1 =
 * Lambda(e_1) with Lambda', Lambda''. Filled in steps, as far as the order asks:
 * stage_one (the value), then alpha1_grad, alpha1_hess, alpha1_third. */
typedef struct {
    fc_real a, e, l, t;                  /* alpha_1 and its gradient */
    fc_real ee, el, et, ll, lt, tt;      /* second partials */
#if FC_MAX_ORDER >= 4
    fc_real eee, eel, eet, ell, elt, ett, lll, llt, ltt, ttt; /* third */
#endif
    fc_real ld, ld_e, ld_ee;
    /* what the steps share: e_1, eta_1^2, 1/s, tanh, mu y_r^(k+1), the root's R^(k),
     * the gradient of alphabar_1 (g*), -H' and P'' - lambda H'' */
    const fc_real *ups;
    fc_real x, eta2, i1, th, k1, R1, R2, R3, ge, gl, gt, gel, gee;
} alpha1;

/* alphabar_1 = P(e) - lambda_1 H(e) + mu y_r'(t) with P(e) = -c_1 e - eps_bar tanh(k1 e),
 * H(e) = e / s, s = sqrt(e^2 + eta_1^2). In (e_1, lambda_1, t) the reference enters
 * only through the last term (ups[k] = mu y_r^(k+1)), so the only mixed partials
 * are in (e_1, lambda_1). Returns alphabar_1. */
static fc_real stage_one(const fc_agent *a, fc_real e, const fc_real *ups, alpha1 *r)
{
    const fc_agent_config *c = &a->cfg;
    const fc_real eta2 = c->eta[0] * c->eta[0];
    const fc_real k1 = c->eps_bar[0] * a->inv_kappa, th = FC_TANH(e * k1); /* first: see robust_terms */
    const fc_real s = FC_SQRT(e * e + eta2), i1 = FC_R(1) / s;
    r->x = e;
    r->eta2 = eta2;
    r->i1 = i1;
    r->th = th;
    r->k1 = k1;
    r->ups = ups;
    r->ld = e * e * i1 * c->chi[0];
    return -c->c[0] * e + ups[0] - e * i1 * a->lambda[0] - c->eps_bar[0] * th;
}

/* alpha_1 = R(alphabar_1) and its gradient from the root's derivatives dk */
static inline void alpha1_from_root(const fc_agent *a, const fc_real dk[4], alpha1 *r)
{
    const fc_agent_config *c = &a->cfg;
    const fc_real e = r->x, eta2 = r->eta2, i1 = r->i1, i3 = i1 * i1 * i1;
    const fc_real sech2 = FC_R(1) - r->th * r->th;
    r->gel = -eta2 * i3; /* -H' */
    r->ge = -c->c[0] - c->eps_bar[0] * r->k1 * sech2 + a->lambda[0] * r->gel;
    r->gl = -e * i1;
    r->gt = r->ups[1];
    r->ld_e = c->chi[0] * e * (e * e + FC_R(2) * eta2) * i3;
    const fc_real R1 = dk[1];
    r->R1 = R1;
    r->R2 = dk[2];
    r->R3 = dk[3];
    r->a = dk[0];
    r->e = R1 * r->ge;
    r->l = R1 * r->gl;
    r->t = R1 * r->gt;
}

/* the same with the root's derivatives up to `order` */
static void alpha1_grad(const fc_agent *a, fc_real ab1, int order, alpha1 *r)
{
    fc_real dk[4];
    fc_root_derivs(a, 0, ab1, order, dk); /* first: the chain goes through it */
    alpha1_from_root(a, dk, r);
}

/* alpha_ij = R'' g_i g_j + R' g_ij; g_ee = P'' - lambda H'', g_el = -H', g_tt = ups[2] */
static void alpha1_hess(const fc_agent *a, alpha1 *r)
{
    const fc_agent_config *c = &a->cfg;
    const fc_real e = r->x, eta2 = r->eta2, i1 = r->i1, i2 = i1 * i1, i5 = i2 * i2 * i1;
    const fc_real th = r->th, sech2 = FC_R(1) - th * th, k1 = r->k1;
    const fc_real R1 = r->R1, R2 = r->R2, ge = r->ge, gl = r->gl, gt = r->gt;
    r->gee = FC_R(2) * c->eps_bar[0] * k1 * k1 * th * sech2 + a->lambda[0] * FC_R(3) * eta2 * e * i5;
    r->ld_ee = c->chi[0] * eta2 * (FC_R(2) * eta2 - e * e) * i5;
    if (c->power[0] == 1) { /* alpha_1 = alphabar_1 */
        r->ee = r->gee;
        r->el = r->gel;
        r->tt = r->ups[2];
        r->et = r->ll = r->lt = FC_R(0);
        return;
    }
    r->ee = R2 * ge * ge + R1 * r->gee;
    r->el = R2 * ge * gl + R1 * r->gel;
    r->et = R2 * ge * gt;
    r->ll = R2 * gl * gl;
    r->lt = R2 * gl * gt;
    r->tt = R2 * gt * gt + R1 * r->ups[2];
}

#if FC_MAX_ORDER >= 4
/* alpha_ijk = R''' g_i g_j g_k + R'' (g_ij g_k + g_ik g_j + g_jk g_i) + R' g_ijk;
 * g_eee = P''' - lambda H''', g_eel = -H'', g_ttt = ups[3], every other g_ijk 0 */
static void alpha1_third(const fc_agent *a, alpha1 *r)
{
    const fc_agent_config *c = &a->cfg;
    const fc_real e = r->x, eta2 = r->eta2, i1 = r->i1, i2 = i1 * i1, i5 = i2 * i2 * i1, i7 = i5 * i2;
    const fc_real th = r->th, sech2 = FC_R(1) - th * th, k1 = r->k1;
    const fc_real H2 = FC_R(-3) * eta2 * e * i5, H3 = FC_R(-3) * eta2 * (eta2 - FC_R(4) * e * e) * i7;
    const fc_real geee = FC_R(2) * c->eps_bar[0] * k1 * k1 * k1 * sech2 * (sech2 - FC_R(2) * th * th) -
                         a->lambda[0] * H3;
    if (c->power[0] == 1) { /* alpha_1 = alphabar_1 */
        r->eee = geee;
        r->eel = -H2;
        r->ttt = r->ups[3];
        r->eet = r->ell = r->elt = r->ett = r->lll = r->llt = r->ltt = FC_R(0);
        return;
    }
    const fc_real R1 = r->R1, R2 = r->R2, R3 = r->R3;
    const fc_real ge = r->ge, gl = r->gl, gt = r->gt, gel = r->gel, gee = r->gee, gtt = r->ups[2];
    const fc_real R3e = R3 * ge, R3l = R3 * gl, R3t = R3 * gt;
    r->eee = R3e * ge * ge + FC_R(3) * R2 * gee * ge + R1 * geee;
    r->eel = R3e * ge * gl + R2 * (gee * gl + FC_R(2) * gel * ge) - R1 * H2;
    r->eet = R3e * ge * gt + R2 * gee * gt;
    r->ell = R3e * gl * gl + FC_R(2) * R2 * gel * gl;
    r->elt = R3e * gl * gt + R2 * gel * gt;
    r->ett = R3e * gt * gt + R2 * gtt * ge;
    r->lll = R3l * gl * gl;
    r->llt = R3l * gl * gt;
    r->ltt = R3l * gt * gt + R2 * gtt * gl;
    r->ttt = R3t * gt * gt + FC_R(3) * R2 * gtt * gt + R1 * r->ups[3];
}
#endif

#if FC_MAX_ORDER >= 4
/* n = 4 with p_1 = p_2 = 1 (order4-ring): the general path's formulas with their
 * zeros dropped, in scalars. alpha_1 = alphabar_1 (second partials ee, el, tt,
 * third eee, eel, ttt only), alpha_2 = Abar_2, the couplings of stages 2 and 3
 * are -e_1 and -e_2, pi = 1 and H_2 = sum_b a_b^2; the last stage needs only
 * eps4 = eps3' (no neighbour loop). The comments name the general path's arrays.
 * Stage 2's tanh is called as soon as its argument is known, with stage 1's
 * second and third partials after it; alpha_2'' along f2 and m comes before stage
 * 3's tanh (measured: after it, the ~40 values it keeps live across the call cost
 * more in spills than the overlap gains). */
static fc_status linear4(const fc_agent *a, const fc_real *x, fc_real abar_sum, fc_real A, fc_real G,
                         fc_real a2, fc_real e1, fc_real eps2, fc_real eps3, fc_real eps4, fc_real x4p,
                         fc_real ab1, alpha1 *s1, fc_agent_output *out)
{
    /* alpha_1 = alphabar_1 (p_1 = 1): fc_root_derivs' values for power 1, without
     * the call and the spills around it. The basis comes in the last stage, after
     * its tanh (last_stage) */
    const fc_real dk1[4] = {ab1, FC_R(1), FC_R(0), FC_R(0)};
    alpha1_from_root(a, dk1, s1);
    out->alpha[0] = s1->a;
    const fc_real ge = s1->e, gl = s1->l, gt = s1->t;
    const fc_real ld1 = s1->ld, ld1e = s1->ld_e, x3 = x[2];
    /* ---- stage 2: W(e_2, P_1) first */
    const fc_real e2 = x[1] - s1->a, P1 = FC_R(1) + G * ge * ge;
    robust r2;
    robust_value(a, 1, fc_stage_gain(1, abar_sum), e2, P1, &r2);
    /* while the tanh is in: stage 1's second and third partials, which for p_1 = 1 are
     * those of alphabar_1 (alpha1_hess and alpha1_third without the root's terms),
     * inline: no calls, and nothing spilled around them */
    const fc_agent_config *c = &a->cfg;
    const fc_real gel = s1->gel, gtt = s1->ups[2], s1ttt = s1->ups[3];
    fc_real gee, s1eee, s1eel, s1ld_ee;
    {
        const fc_real e = s1->x, eta2 = s1->eta2, i1 = s1->i1, i2 = i1 * i1, i5 = i2 * i2 * i1, i7 = i5 * i2;
        const fc_real th = s1->th, sech2 = FC_R(1) - th * th, k1 = s1->k1;
        gee = FC_R(2) * c->eps_bar[0] * k1 * k1 * th * sech2 + a->lambda[0] * FC_R(3) * eta2 * e * i5;
        s1ld_ee = c->chi[0] * eta2 * (FC_R(2) * eta2 - e * e) * i5;
        const fc_real H2 = FC_R(-3) * eta2 * e * i5, H3 = FC_R(-3) * eta2 * (eta2 - FC_R(4) * e * e) * i7;
        s1eee = FC_R(2) * c->eps_bar[0] * k1 * k1 * k1 * sech2 * (sech2 - FC_R(2) * th * th) - a->lambda[0] * H3;
        s1eel = -H2;
    }
    const fc_real K2 = gt + ge * eps2 + gl * ld1;
    const fc_real ab2 = K2 + r2.W - e1, e3 = x3 - ab2;
    robust_d1(a, 1, &r2);
    robust_d2(a, &r2); /* here: fewer values live across its call */
    const fc_real We = r2.W_e, WP = r2.W_P, GG = FC_R(2) * G * ge;
    const fc_real uPe = GG * gee, uPl = GG * gel; /* uP */
    /* g2 = grad alpha_2 in (e_1, lambda_1, t, x_2, eps2, lambda_2): We, ge, -L at the last three */
    const fc_real g2e = gee * eps2 + gel * ld1 + gl * ld1e - FC_R(1) - We * ge + WP * uPe;
    const fc_real g2l = gel * eps2 - We * gl + WP * uPl, g2t = gtt - We * gt;
    /* ---- varphi_2^2, K_3; stage 3's W(e_3, P_2) */
    const fc_real D = We + A * ge, ld2 = r2.ld;
    const fc_real P2 = FC_R(1) + G * g2e * g2e + D * D + a2 * ge * ge;
    const fc_real K3 = g2e * eps2 + g2l * ld1 + g2t + We * x3 + ge * eps3 - r2.L * ld2;
    out->phi[0] = r2.phi;
    out->known[0] = K2;
    out->e[1] = e2;
    out->abar[1] = ab2;
    out->lambda_dot[1] = ld2;
    out->alpha[1] = ab2;
    /* ---- Abar_2'' (yE, yP, lr and the (z1, z1) block h) along f2 and m */
    const fc_real Wee = r2.W_ee, WeP = r2.W_eP, WPP = r2.W_PP;
    const fc_real yEe = WeP * uPe - Wee * ge, yEl = WeP * uPl - Wee * gl, yEt = -Wee * gt;
    const fc_real yPe = WPP * uPe - WeP * ge, yPl = WPP * uPl - WeP * gl;
    const fc_real lre = r2.L_e * ge - r2.L_P * uPe, lrl = r2.L_e * gl - r2.L_P * uPl, lrt = r2.L_e * gt;
    const fc_real G2 = FC_R(2) * G * WP;
    const fc_real h00 = s1eee * eps2 + s1eel * ld1 + FC_R(2) * ld1e * gel + gl * s1ld_ee - ge * yEe +
                        uPe * yPe - We * gee + G2 * (gee * gee + ge * s1eee);
    const fc_real h01 = s1eel * eps2 - ge * yEl + uPe * yPl - We * gel + G2 * (gee * gel + ge * s1eel);
    const fc_real h02 = -gt * yEe, h11 = -gl * yEl + uPl * yPl + G2 * gel * gel, h12 = -gt * yEl;
    const fc_real h22 = s1ttt - gt * yEt - We * gtt;
    /* hf = Abar_2'' f2, f2 = (eps2, Lambda_1, 1, x_3, eps3, Lambda_2) */
    const fc_real hfe = h00 * eps2 + h01 * ld1 + h02 + yEe * x3 + gee * eps3 + lre * ld2;
    const fc_real hfl = h01 * eps2 + h11 * ld1 + h12 + yEl * x3 + gel * eps3 + lrl * ld2;
    const fc_real hft = h02 * eps2 + h12 * ld1 + h22 + yEt * x3 + lrt * ld2;
    const fc_real hfx = yEe * eps2 + yEl * ld1 + yEt + Wee * x3 - r2.L_e * ld2;
    const fc_real hfp = gee * eps2 + gel * ld1;
    const fc_real hfL = lre * eps2 + lrl * ld1 + lrt - r2.L_e * x3;
    /* hm = Abar_2'' m, m = (G g2e, 0, 0, D, A D + a2 ge, 0) */
    const fc_real me = G * g2e, mp = A * D + a2 * ge;
    const fc_real hme = h00 * me + yEe * D + gee * mp, hml = h01 * me + yEl * D + gel * mp;
    const fc_real hmt = h02 * me + yEt * D, hmx = yEe * me + Wee * D, hmp = gee * me;
    const fc_real hmL = lre * me - r2.L_e * D;
    /* K_3' = hf + f2'^T g2 */
    const fc_real ld2e = r2.ld_e, ld2P = r2.ld_P, g2L = -r2.L;
    const fc_real dKe = hfe + g2l * ld1e + g2L * (ld2P * uPe - ld2e * ge);
    const fc_real dKl = hfl + g2L * (ld2P * uPl - ld2e * gl);
    const fc_real dKt = hft - g2L * ld2e * gt, dKx = hfx + g2L * ld2e, dKp = hfp + g2e;
    robust r3;
    robust_value(a, 2, fc_stage_gain(2, abar_sum), e3, P2, &r3);
    /* ---- stage 3: its W is in; Abar_3 = K_3 + W - e_2, P_2' = 2 hm, e_3' = e_x3 - g2 */
    const fc_real ab3 = K3 + r3.W - e2;
    fc_real dk[4] = {ab3, FC_R(1), FC_R(0), FC_R(0)};
    if (a->cfg.power[2] != 1)
        fc_root_derivs(a, 2, ab3, 1, dk);
    robust_d1(a, 2, &r3);
    const fc_real R = dk[1], W3e = r3.W_e, W3P2 = FC_R(2) * r3.W_P;
    /* g3 = grad alpha_3 in z3 (H_2 does not enter: pi' = 0) */
    const fc_real g3e = R * (dKe - W3e * g2e + W3P2 * hme + ge);
    const fc_real g3l = R * (dKl - W3e * g2l + W3P2 * hml + gl);
    const fc_real g3t = R * (dKt - W3e * g2t + W3P2 * hmt + gt);
    const fc_real g3x2 = R * (dKx - W3e * We + W3P2 * hmx - FC_R(1));
    const fc_real g3p2 = R * (dKp - W3e * ge + W3P2 * hmp);
    const fc_real g3L2 = R * (hfL + W3e * r2.L + W3P2 * hmL);
    const fc_real g3x3 = R * (We + W3e), g3p3 = R * ge, g3L3 = -R * r3.L;
    /* ---- stage 4: the raw partials A d/de_1, -a_b d/de_1, d/dx_k + A d/deps_k, -a_b d/deps_k */
    const fc_real rx2 = g3x2 + A * g3p2, rx3 = g3x3 + A * g3p3;
    const fc_real P3 = FC_R(1) + G * g3e * g3e + rx2 * rx2 + rx3 * rx3 + a2 * (g3p2 * g3p2 + g3p3 * g3p3);
    const fc_real K4 = g3t + g3l * ld1 + g3L2 * ld2 + g3L3 * r3.ld + g3e * eps2 + g3x2 * x3 + g3p2 * eps3 +
                       g3x3 * x4p + g3p3 * eps4;
    const fc_real e4 = x[3] - dk[0];
    out->phi[1] = r3.phi;
    out->known[1] = K3;
    out->e[2] = e3;
    out->abar[2] = ab3;
    out->lambda_dot[2] = r3.ld;
    out->alpha[2] = dk[0];
    fc_real k;
    const fc_status st = last_stage_basis(a, x, abar_sum, e4, e3, K4, P3, &k, out);
    return st != FC_OK ? st : finish(out, 4, k);
}
#endif

/* ------------------------------------------------------------ the kernel */

fc_status fc_kernel_closed(const fc_agent *a, const fc_real *x, const fc_real *x_nb,
                           const fc_real *a_nb, fc_real mu, const fc_real *yr,
                           fc_agent_output *out)
{
    const fc_agent_config *c = &a->cfg;
    const int n = c->order, B = c->n_slots;
    /* e_1 and stage 1's tanh first; then the other reduced variables, the root,
     * the last step's basis (see the top of the file) */
    const fc_real y0 = mu > FC_R(0) ? yr[0] : FC_R(0);
    /* differences first: x_1 - x_{b,1} is exact near consensus (Sterbenz), where
     * A x_1 - sum_b a_b x_{b,1} cancels to ulps of A x_1 */
    fc_real e1 = FC_R(0);
    for (int b = 0; b < B; b++)
        e1 += a_nb[b] * (x[0] - x_nb[b * n]);
    e1 += mu * (x[0] - y0);
    /* ups[k] = mu y_r^(k+1), 0 unless pinned (yr may be NULL then) */
    fc_real ups[4] = {FC_R(0), FC_R(0), FC_R(0), FC_R(0)};
    if (mu > FC_R(0))
        for (int k = 0; k < n; k++)
            ups[k] = mu * yr[k + 1];
    alpha1 s1;
    const fc_real ab1 = stage_one(a, e1, ups, &s1);

    /* ---- the other reduced variables eps2, eps3, H_2 (eps2 by differences too) */
    const int p1 = n >= 2 ? c->power[0] : 1, p2 = n >= 3 ? c->power[1] : 1;
    const powd x2 = pow_derivs(n >= 2 ? x[1] : FC_R(0), p1);
    const powd x3 = pow_derivs(n >= 3 ? x[2] : FC_R(0), p2);
    fc_real abar_sum = FC_R(0), a2_sum = FC_R(0), eps2 = FC_R(0), eps3 = FC_R(0);
    fc_real H = FC_R(0), eps4 = FC_R(0), x4p = FC_R(0);
    /* n = 4 with p_1 = p_2 = 1: a linear chain up to x_4, whose last stage needs
     * only eps4 = eps3' (no neighbour loop) */
    const int lin4 = n == 4 && p1 == 1 && p2 == 1;
    /* one loop per case: no tests per neighbour */
    if (lin4) {
        const int p3 = c->power[2];
        x4p = powi(x[3], p3);
        for (int b = 0; b < B; b++) {
            const fc_real ab = a_nb[b], *xb = x_nb + b * n;
            abar_sum += ab;
            a2_sum += ab * ab;
            eps2 += ab * (x[1] - xb[1]);
            eps3 += ab * (x[2] - xb[2]);
            eps4 += ab * (x4p - (p3 == 1 ? xb[3] : powi(xb[3], p3)));
        }
    } else if (n == 2) {
        for (int b = 0; b < B; b++) {
            const fc_real ab = a_nb[b];
            abar_sum += ab;
            a2_sum += ab * ab;
            eps2 += ab * (x2.f - powi(x_nb[b * n + 1], p1));
        }
    } else {
        for (int b = 0; b < B; b++) {
            const fc_real ab = a_nb[b], *xb = x_nb + b * n;
            abar_sum += ab;
            a2_sum += ab * ab;
            if (n >= 3) {
                const powd xb2 = pow_derivs(xb[1], p1);
                const fc_real api = ab * xb2.d1;
                eps2 += ab * (x2.f - xb2.f);
                eps3 -= api * powi(xb[2], p2);
                H += api * api;
            }
        }
    }
    const fc_real A = abar_sum + mu, Api = A * x2.d1;
    eps2 += mu * x2.f - ups[0];
    if (lin4) {
        H = a2_sum;
        eps3 += mu * x[2] - ups[1];
        eps4 += mu * x4p - ups[2];
    } else {
        eps3 += Api * x3.f - ups[1];
    }
    const fc_real G = A * A + a2_sum; /* |d e_1 / d(x_1, x_{b,1})|^2 */

    basis bs;
    if (n == 1) {
        const fc_status st = basis_eval(a, 0, x, &bs);
        if (st != FC_OK)
            return st;
    }
    out->e[0] = e1;
    out->lambda_dot[0] = s1.ld;
    if (n == 1) {
        out->abar[0] = ab1 - bs.F;
        fc_control_law(c, e1, ab1 - bs.F, out);
        return finish(out, 1, basis_rates(a, 0, &bs, e1, out));
    }
    out->abar[0] = ab1;
#if FC_MAX_ORDER >= 4
    if (lin4)
        return linear4(a, x, abar_sum, A, G, a2_sum, e1, eps2, eps3, eps4, x4p, ab1, &s1, out);
#endif
    alpha1_grad(a, ab1, n - 1, &s1);
    const fc_status st = basis_eval(a, n - 1, x, &bs);
    if (st != FC_OK)
        return st;
    out->alpha[0] = s1.a;
    /* varphi_1^2 = 1 + |d alpha_1 / d(x_1, x_{b,1})|^2; K_2 = alpha_1' along (eps2, Lambda_1, 1) */
    const fc_real e2 = x[1] - s1.a;
    const fc_real P1 = FC_R(1) + G * s1.e * s1.e;
    const fc_real K2 = s1.t + s1.e * eps2 + s1.l * s1.ld;
    if (n == 2) {
        return finish(out, 2, last_stage(a, abar_sum, e2, e1, K2, P1, &bs, out));
    }

    /* ---- stage 2: Abar_2 = K_2 + W(e_2, P_1) + M(e_1, e_2) in z2 = (z1, x_2, eps2, lambda_2).
     * Gradients in (z1, x_2): ue of e_2, uP of P_1, Kv of K_2 (its eps2 partial is alpha_1e). */
    const int d2 = n >= 4 ? 2 : 1; /* the order alpha_2 is needed to (n - 2) */
    robust r2;
    robust_value(a, 1, fc_stage_gain(1, abar_sum), e2, P1, &r2);
    alpha1_hess(a, &s1); /* while the tanh is in */
    const fc_real ue[4] = {-s1.e, -s1.l, -s1.t, FC_R(1)};
    const fc_real gG = FC_R(2) * G * s1.e;
    const fc_real uP[4] = {gG * s1.ee, gG * s1.el, gG * s1.et, FC_R(0)};
    const fc_real Kv[3] = {s1.et + s1.ee * eps2 + s1.el * s1.ld + s1.l * s1.ld_e,
                           s1.lt + s1.el * eps2 + s1.ll * s1.ld, s1.tt + s1.et * eps2 + s1.lt * s1.ld};
    const coupling m2 = couple(p1, e1, e2, d2);
    const fc_real ab2 = K2 + m2.v + r2.W;
    robust_d1(a, 1, &r2);
    const fc_real Ue = r2.W_e + m2.d2;
    const fc_real dA[6] = {Kv[0] + m2.d1 + Ue * ue[0] + r2.W_P * uP[0], Kv[1] + Ue * ue[1] + r2.W_P * uP[1],
                           Kv[2] + Ue * ue[2] + r2.W_P * uP[2], Ue, s1.e, -r2.L};
    fc_real dk[4];
    fc_root_derivs(a, 1, ab2, d2, dk);
    /* varphi_2^2 and K_3 = alpha_2' along f2 = (eps2, Lambda_1, 1, x_3^p2, eps3, Lambda_2), as
     * R' times sums of Abar_2' (formed while the root is in); the raw x_2 partial is
     * D = d/dx_2 + A pi(x_2) d/deps2 (docs/controller.md) */
    const fc_real f2[6] = {eps2, s1.ld, FC_R(1), x3.f, eps3, r2.ld};
    const fc_real DA = dA[Z_X2] + Api * dA[Z_E2];
    const fc_real PA = G * dA[Z_E] * dA[Z_E] + DA * DA + H * dA[Z_E2] * dA[Z_E2];
    fc_real KA = FC_R(0);
    for (int i = 0; i < 6; i++)
        KA += dA[i] * f2[i];
    out->phi[0] = r2.phi;
    out->known[0] = K2;
    out->e[1] = e2;
    out->abar[1] = ab2;
    out->lambda_dot[1] = r2.ld;
    out->alpha[1] = dk[0];
    const fc_real e3 = x[2] - dk[0];
    const fc_real P2 = FC_R(1) + dk[1] * dk[1] * PA;
    const fc_real K3 = dk[1] * KA;
    if (n == 3) {
        return finish(out, 3, last_stage(a, abar_sum, e3, e2, K3, P2, &bs, out));
    }

#if FC_MAX_ORDER >= 4
    robust_d2(a, &r2); /* W's second partials: only n = 4 needs them */
    fc_real g2[6];
    for (int i = 0; i < 6; i++)
        g2[i] = dk[1] * dA[i];
    const fc_real D = dk[1] * DA;
    /* ---- n = 4. Stage 3 needs alpha_2'' only along f2 (for K_3') and along m (varphi_2^2' =
     * 2 alpha_2'' m + ...): alpha_2'' v = R'' (Abar' v) Abar' + R' Abar'' v, with Abar_2'' in
     * (z1, x_2): K_2'' + sum_ab U_ab u_a u_b^T - U_e alpha_1'' + W_P P_1'', U = W + M,
     * u = (e_1, e_2, P_1); its eps2 row alpha_1e', its lambda_2 row -(L_e ue + L_P uP). */
    alpha1_third(a, &s1);
    const fc_real m[6] = {G * g2[Z_E], FC_R(0), FC_R(0), D, Api * D + H * g2[Z_E2], FC_R(0)};
    /* cppcheck-suppress unassignedVariable ; written through ws[] below, which cppcheck 2.10 does not follow */
    fc_real hf[6], hm[6];
    {
        const fc_real Uee = r2.W_ee + m2.d22;
        fc_real yE[4], yP[4], lr[4];
        for (int j = 0; j < 4; j++) {
            yE[j] = Uee * ue[j] + r2.W_eP * uP[j];
            yP[j] = r2.W_eP * ue[j] + r2.W_PP * uP[j];
            lr[j] = -(r2.L_e * ue[j] + r2.L_P * uP[j]);
        }
        yE[0] += m2.d12;
        const fc_real y10 = m2.d12 * ue[0], y11 = m2.d12 * ue[1], y12 = m2.d12 * ue[2];
        /* the (z1, z1) block, entry (i, j) = K_2ij + Q_ij - U_e alpha_1ij + W_P P_1ij */
        const fc_real G2 = FC_R(2) * G * r2.W_P, ld = s1.ld, lde = s1.ld_e, ae = s1.e;
        const fc_real h00 = s1.eet + s1.eee * eps2 + s1.eel * ld + FC_R(2) * lde * s1.el + s1.l * s1.ld_ee +
                            y10 + ue[0] * yE[0] + uP[0] * yP[0] - Ue * s1.ee + G2 * (s1.ee * s1.ee + ae * s1.eee);
        const fc_real h01 = s1.elt + s1.eel * eps2 + s1.ell * ld + lde * s1.ll + y11 + ue[0] * yE[1] +
                            uP[0] * yP[1] - Ue * s1.el + G2 * (s1.ee * s1.el + ae * s1.eel);
        const fc_real h02 = s1.ett + s1.eet * eps2 + s1.elt * ld + lde * s1.lt + y12 + ue[0] * yE[2] +
                            uP[0] * yP[2] - Ue * s1.et + G2 * (s1.ee * s1.et + ae * s1.eet);
        const fc_real h11 = s1.llt + s1.ell * eps2 + s1.lll * ld + ue[1] * yE[1] + uP[1] * yP[1] - Ue * s1.ll +
                            G2 * (s1.el * s1.el + ae * s1.ell);
        const fc_real h12 = s1.ltt + s1.elt * eps2 + s1.llt * ld + ue[1] * yE[2] + uP[1] * yP[2] - Ue * s1.lt +
                            G2 * (s1.el * s1.et + ae * s1.elt);
        const fc_real h22 = s1.ttt + s1.ett * eps2 + s1.ltt * ld + ue[2] * yE[2] + uP[2] * yP[2] - Ue * s1.tt +
                            G2 * (s1.et * s1.et + ae * s1.ett);
        const fc_real aer[3] = {s1.ee, s1.el, s1.et};
        const fc_real *vs[2] = {f2, m};
        fc_real *ws[2] = {hf, hm};
        for (int k = 0; k < 2; k++) {
            const fc_real *v = vs[k];
            fc_real *w = ws[k];
            w[0] = h00 * v[0] + h01 * v[1] + h02 * v[2] + yE[0] * v[3] + aer[0] * v[4] + lr[0] * v[5];
            w[1] = h01 * v[0] + h11 * v[1] + h12 * v[2] + yE[1] * v[3] + aer[1] * v[4] + lr[1] * v[5];
            w[2] = h02 * v[0] + h12 * v[1] + h22 * v[2] + yE[2] * v[3] + aer[2] * v[4] + lr[2] * v[5];
            w[3] = yE[0] * v[0] + yE[1] * v[1] + yE[2] * v[2] + yE[3] * v[3] + lr[3] * v[5];
            w[4] = aer[0] * v[0] + aer[1] * v[1] + aer[2] * v[2];
            w[5] = lr[0] * v[0] + lr[1] * v[1] + lr[2] * v[2] + lr[3] * v[3];
            if (dk[2] != FC_R(0)) { /* p_2 > 1 */
                fc_real Av = FC_R(0);
                for (int i = 0; i < 6; i++)
                    Av += dA[i] * v[i];
                const fc_real s = dk[2] * Av;
                for (int i = 0; i < 6; i++)
                    w[i] = dk[1] * w[i] + s * dA[i];
            } else if (dk[1] != FC_R(1)) {
                for (int i = 0; i < 6; i++)
                    w[i] *= dk[1];
            }
        }
    }

    /* ---- stage 3: Abar_3 = K_3 + W(e_3, P_2) + M(e_2, e_3); its gradient in
     * z3 = (z2, x_3, eps3, H_2, lambda_3) from K_3' = alpha_2'' f2 + f2'^T alpha_2',
     * P_2' = 2 alpha_2'' m + (the x_2 and H_2 terms) and e_3' = e_x3 - alpha_2' */
    fc_real dK3[NZ], dP2[NZ];
    for (int j = 0; j < 6; j++) {
        /* cppcheck-suppress uninitvar ; hf and hm are filled through ws[] in the block above */
        dK3[j] = hf[j];
        /* cppcheck-suppress uninitvar ; as hf */
        dP2[j] = FC_R(2) * hm[j];
    }
    dK3[Z_E] += g2[Z_L1] * s1.ld_e;
    for (int j = 0; j < 3; j++)
        dK3[j] += g2[Z_L2] * (r2.ld_e * ue[j] + r2.ld_P * uP[j]);
    dK3[Z_X2] += g2[Z_L2] * r2.ld_e;
    dK3[Z_E2] += g2[Z_E];
    dK3[Z_X3] = g2[Z_X2] * x3.d1;
    dK3[Z_E3] = g2[Z_E2];
    dK3[Z_H] = dK3[Z_L3] = FC_R(0);
    dP2[Z_X2] += FC_R(2) * D * A * x2.d2 * g2[Z_E2];
    dP2[Z_X3] = dP2[Z_E3] = dP2[Z_L3] = FC_R(0);
    dP2[Z_H] = g2[Z_E2] * g2[Z_E2];
    robust r3;
    robust_terms(a, 2, fc_stage_gain(2, abar_sum), e3, P2, 1, &r3);
    const coupling m3 = couple(p2, e2, e3, 1);
    const fc_real ab3 = K3 + r3.W + m3.v;
    out->phi[1] = r3.phi;
    out->known[1] = K3;
    out->e[2] = e3;
    out->abar[2] = ab3;
    out->lambda_dot[2] = r3.ld;
    fc_root_derivs(a, 2, ab3, 1, dk);
    out->alpha[2] = dk[0];
    fc_real g3[NZ];
    {
        const fc_real Ue3 = r3.W_e + m3.d2;
        for (int j = 0; j < 6; j++)
            g3[j] = dK3[j] - Ue3 * g2[j] + r3.W_P * dP2[j];
        for (int j = 0; j < 4; j++)
            g3[j] += m3.d1 * ue[j];
        g3[Z_X3] = dK3[Z_X3] + Ue3;
        g3[Z_E3] = dK3[Z_E3];
        g3[Z_H] = r3.W_P * dP2[Z_H];
        g3[Z_L3] = -r3.L;
        for (int j = 0; j < NZ; j++)
            g3[j] *= dk[1];
    }

    /* ---- stage 4: varphi_3^2 and K_4 from the raw partials of alpha_3
     * (docs/controller.md); the neighbours' x_{b,1} partials in a2_sum */
    const fc_real e4 = x[3] - dk[0]; /* lin4 took linear4 above */
    const int p3 = c->power[2];
    x4p = powi(x[3], p3);
    const fc_real r1 = A * g3[Z_E];
    const fc_real rx2 = g3[Z_X2] + Api * g3[Z_E2] + A * x2.d2 * x3.f * g3[Z_E3];
    const fc_real rx3 = g3[Z_X3] + Api * x3.d1 * g3[Z_E3];
    fc_real P3 = FC_R(1) + r1 * r1 + rx2 * rx2 + rx3 * rx3 + a2_sum * g3[Z_E] * g3[Z_E];
    fc_real K4 = g3[Z_T] + g3[Z_L1] * s1.ld + g3[Z_L2] * r2.ld + g3[Z_L3] * r3.ld + g3[Z_E] * eps2 +
                 rx2 * x3.f + rx3 * x4p - ups[1] * g3[Z_E2] - ups[2] * g3[Z_E3];
    for (int b = 0; b < B; b++) {
        const fc_real ab = a_nb[b], *xb = x_nb + b * n;
        const powd xb2 = pow_derivs(xb[1], p1), xb3 = pow_derivs(xb[2], p2);
        const fc_real rb2 = -ab * (xb2.d1 * g3[Z_E2] + xb2.d2 * xb3.f * g3[Z_E3] -
                                   FC_R(2) * ab * xb2.d1 * xb2.d2 * g3[Z_H]);
        const fc_real rb3 = -ab * xb2.d1 * xb3.d1 * g3[Z_E3];
        P3 += rb2 * rb2 + rb3 * rb3;
        K4 += rb2 * xb3.f + rb3 * powi(xb[3], p3);
    }
    return finish(out, 4, last_stage(a, abar_sum, e4, e3, K4, P3, &bs, out));
#else
    return FC_E_AGENT_ORDER; /* not reached: validate() caps n at FC_MAX_ORDER */
#endif
}
