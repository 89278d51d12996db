/* fc_agent.c - the per-agent backstepping step on jets (docs/controller.md). */
#include "pyfc/fc_agent.h"
#include "fc_jet.h"
#include "fc_math.h"

/* ---------------------------------------------------------------- validation */

static int finite_pos(fc_real v) { return FC_IS_FINITE(v) && v > FC_R(0); }

static fc_status validate_fuzzy(const fc_fuzzy *f, int q)
{
    if (f->n_inputs != q || f->n_rules < 1 || f->n_rules > FC_MAX_RULES)
        return FC_E_AGENT_FLS;
    for (int w = 0; w < f->n_rules; w++)
        for (int k = 0; k < q; k++)
            if (!FC_IS_FINITE(f->centre[w][k]) || !finite_pos(f->half_inv_var[w][k]))
                return FC_E_AGENT_FLS;
    return FC_OK;
}

static fc_status validate(const fc_agent_config *c)
{
    if (c->order < 1 || c->order > FC_MAX_ORDER)
        return FC_E_AGENT_ORDER;
    if (c->n_slots < 0 || c->n_slots > FC_MAX_NEIGHBOURS)
        return FC_E_AGENT_SLOTS;
    const int n = c->order;
    for (int l = 0; l < n - 1; l++)
        if (c->power[l] < 1 || c->power[l] > FC_MAX_POWER || c->power[l] % 2 == 0)
            return FC_E_AGENT_POWER;
    for (int q = 0; q < n; q++) {
        if (!finite_pos(c->c[q]))
            return FC_E_AGENT_C;
        if (!finite_pos(c->gamma[q]) || !finite_pos(c->gamma_nb[q]))
            return FC_E_AGENT_GAMMA;
        if (!finite_pos(c->chi[q]))
            return FC_E_AGENT_CHI;
        if (!finite_pos(c->eta[q]))
            return FC_E_AGENT_ETA;
        if (!FC_IS_FINITE(c->eps_bar[q]) || c->eps_bar[q] < FC_R(0))
            return FC_E_AGENT_EPS_BAR;
        if (!FC_IS_FINITE(c->lambda0[q]))
            return FC_E_AGENT_LAMBDA0;
        if (c->has_fls[q]) {
            fc_status st = validate_fuzzy(&c->fls[q], q + 1);
            if (st != FC_OK)
                return st;
            for (int w = 0; w < c->fls[q].n_rules; w++)
                if (!FC_IS_FINITE(c->theta0[q][w]))
                    return FC_E_AGENT_THETA0;
        }
    }
    if (!finite_pos(c->m))
        return FC_E_AGENT_M;
    if (!finite_pos(c->p))
        return FC_E_AGENT_P;
    if (!finite_pos(c->kappa))
        return FC_E_AGENT_KAPPA;
    if (!FC_IS_FINITE(c->delta) || c->delta < FC_R(0) || !(c->delta < FC_R(1)))
        return FC_E_AGENT_DELTA;
    if (c->root_mode != FC_ROOT_EXACT && c->root_mode != FC_ROOT_SMOOTH)
        return FC_E_AGENT_ROOT_MODE;
    if (!finite_pos(c->root_eps)) /* also the exact root's fallback at alphabar = 0 */
        return FC_E_AGENT_ROOT_EPS;
    if (!FC_IS_FINITE(c->phi_max) || c->phi_max < FC_R(0))
        return FC_E_AGENT_PHI_MAX;
    return FC_OK;
}

/* ------------------------------------------------------------ jet workspace
 * Every jet is one slot of jet_stride coefficients (a degree n-1 jet); the
 * groups below are laid out one after another. Indices are 0-based steps:
 * slot l holds step l+1. */
enum {
    G_X, G_XB, G_LAM, G_Y, G_E, G_LAMDOT, G_OMEGA, G_OMEGAB, G_CT, G_CTB, G_F, G_FB,
    G_XPOW, G_XBPOW, G_PHI, G_PHIB, G_ALPHA, G_PX, G_PXB, G_PL, G_PT, G_TMP, G_COUNT
};
#define N_TMP 8

static int group_len(int g, int n, int B)
{
    const int R = FC_MAX_RULES;
    switch (g) {
    case G_X: case G_LAM: case G_E: case G_LAMDOT: case G_OMEGA: case G_F: case G_XPOW:
    case G_PX: case G_PL:
        return n;
    case G_XB: case G_OMEGAB: case G_FB: case G_XBPOW: case G_PXB:
        return B * n;
    case G_CT: return n * n;
    case G_CTB: return B * n * n;
    case G_PHI: return n * R;
    case G_PHIB: return B * n * R;
    case G_Y: return 2;
    case G_ALPHA: case G_PT: return 1;
    case G_TMP: return N_TMP;
    default: return 0;
    }
}

typedef struct {
    fc_real *base;
    int stride;
    int V;
    int n, B;
    int start[G_COUNT];
} jets;

static fc_real *J(const jets *w, int g, int i) { return w->base + (size_t)(w->start[g] + i) * (size_t)w->stride; }
static fc_real *JB(const jets *w, int g, int b, int l) { return J(w, g, b * w->n + l); }
static fc_real *JPHI(const jets *w, int l, int m) { return J(w, G_PHI, l * FC_MAX_RULES + m); }
static fc_real *JPHIB(const jets *w, int b, int l, int m) { return J(w, G_PHIB, (b * w->n + l) * FC_MAX_RULES + m); }
static fc_real *JCT(const jets *w, int r, int l) { return J(w, G_CT, r * w->n + l); }
static fc_real *JCTB(const jets *w, int r, int b, int l) { return J(w, G_CTB, (r * w->B + b) * w->n + l); }

/* ------------------------------------------------------------------- init */

fc_status fc_agent_init(fc_agent *a, const fc_agent_config *cfg)
{
    if (!a || !cfg)
        return FC_E_NULL;
    fc_status st = validate(cfg);
    if (st != FC_OK)
        return st;
    fc_quantizer quant;
    st = fc_quantizer_init(&quant, &cfg->quantizer);
    if (st != FC_OK)
        return st;
    /* (51) of the paper needs the design delta to cover the quantizer's */
    if (cfg->quantizer.kind != FC_QUANT_NONE && cfg->delta < quant.delta * (FC_R(1) - FC_R(1e-6)))
        return FC_E_AGENT_DELTA;

    const int n = cfg->order, B = cfg->n_slots;
    int V = 0;
    for (int l = 0; l < FC_MAX_ORDER; l++) {
        a->var_x[l] = a->var_lam[l] = a->var_th[l] = -1;
        for (int b = 0; b < FC_MAX_NEIGHBOURS; b++)
            a->var_xb[b][l] = a->var_thb[b][l] = -1;
    }
    /* alpha_{n-1} depends on x_{1..n-1}, x_{b,1..n-1}, lambda_{1..n-1}, t,
     * theta_{1..n-1} and theta_{b,1..n-2} */
    for (int l = 0; l < n - 1; l++) {
        a->var_x[l] = V++;
        for (int b = 0; b < B; b++)
            a->var_xb[b][l] = V++;
        a->var_lam[l] = V++;
    }
    a->var_t = (n >= 2) ? V++ : -1;
    for (int l = 0; l < n - 1; l++)
        if (cfg->has_fls[l]) {
            a->var_th[l] = V;
            V += cfg->fls[l].n_rules;
        }
    for (int l = 0; l < n - 2; l++)
        if (cfg->has_fls[l])
            for (int b = 0; b < B; b++) {
                a->var_thb[b][l] = V;
                V += cfg->fls[l].n_rules;
            }
    if (V == 0)
        V = 1; /* n = 1: scalars, as degree-0 jets in a dummy variable */
    a->n_vars = V;
    a->jet_stride = fc_jet_size(V, n - 1);
    int count = 0;
    for (int g = 0; g < G_COUNT; g++)
        count += group_len(g, n, B);
    a->n_jets = count;
    a->cfg = *cfg;
    a->quant = quant;
    fc_agent_reset(a);
    return FC_OK;
}

void fc_agent_reset(fc_agent *a)
{
    if (!a)
        return;
    for (int q = 0; q < FC_MAX_ORDER; q++) {
        a->lambda[q] = a->cfg.lambda0[q];
        for (int w = 0; w < FC_MAX_RULES; w++) {
            a->theta[q][w] = a->cfg.theta0[q][w];
            for (int b = 0; b < FC_MAX_NEIGHBOURS; b++)
                a->theta_nb[b][q][w] = a->cfg.theta0[q][w];
        }
    }
    fc_quantizer_reset(&a->quant);
}

size_t fc_agent_workspace_size(const fc_agent *a)
{
    return a ? (size_t)a->n_jets * (size_t)a->jet_stride : 0;
}

/* ------------------------------------------------------------ scalar maps */

/* g^(k)(w) for k = 0..3 of the root in w = z / 2^(p-1), times the chain
 * factor (1/2^(p-1))^k, so that dk are derivatives with respect to z. */
static void root_derivs(const fc_agent_config *c, int p, fc_real z, fc_real dk[4])
{
    if (p == 1) {
        dk[0] = z;
        dk[1] = FC_R(1);
        dk[2] = dk[3] = FC_R(0);
        return;
    }
    const fc_real g = FC_R(1) / (fc_real)(1L << (p - 1));
    const fc_real w = z * g;
    const fc_real b = FC_R(1) / (fc_real)p;
    /* The exact root's slope is infinite at w = 0 exactly (an agent with no
     * information at all: no live neighbour and not pinned). There, and only
     * there, take the smoothed root's value (also 0) and finite derivatives. */
    if (c->root_mode == FC_ROOT_EXACT && w != FC_R(0)) {
        const fc_real aw = FC_FABS(w), sg = (w > FC_R(0)) ? FC_R(1) : FC_R(-1);
        const fc_real A = (p == 3) ? FC_CBRT(aw) : FC_POW(aw, b); /* |w|^(1/p) */
        const fc_real i1 = FC_R(1) / aw;
        dk[0] = sg * A;
        dk[1] = g * b * A * i1;
        dk[2] = g * g * b * (b - FC_R(1)) * sg * A * i1 * i1;
        dk[3] = g * g * g * b * (b - FC_R(1)) * (b - FC_R(2)) * A * i1 * i1 * i1;
        return;
    }
    /* smooth: w (w^2 + eps^2)^e, e = (1 - p) / (2p) */
    const fc_real e = (FC_R(1) - (fc_real)p) / (FC_R(2) * (fc_real)p);
    const fc_real w2 = w * w, r = w2 + c->root_eps * c->root_eps;
    const fc_real P = (p == 3) ? FC_R(1) / FC_CBRT(r) : FC_POW(r, e); /* r^e */
    const fc_real ir = FC_R(1) / r;
    const fc_real B2 = FC_R(3) * r + FC_R(2) * (e - FC_R(1)) * w2;
    dk[0] = w * P;
    dk[1] = g * P * ir * (r + FC_R(2) * e * w2);
    dk[2] = g * g * FC_R(2) * e * w * P * ir * ir * B2;
    dk[3] = g * g * g * FC_R(2) * e * P * ir * ir * ir *
            ((r + FC_R(2) * (e - FC_R(2)) * w2) * B2 + (FC_R(4) * e + FC_R(2)) * w2 * r);
}

/* ------------------------------------------------------------- jet pieces */

/* phi_w of basis f on input jets in[0..q-1], into JPHI/JPHIB slots out[w]. */
static void fuzzy_jets(const jets *w, const fc_fuzzy *f, fc_real *const *in, fc_real **out, int d)
{
    const int V = w->V, M = f->n_rules;
    fc_real *t1 = J(w, G_TMP, 6), *t2 = J(w, G_TMP, 7);
    fc_real lowest = FC_REAL_MAX;
    for (int r = 0; r < M; r++) {
        fc_jet_zero(out[r], V, d);
        for (int k = 0; k < f->n_inputs; k++) {
            fc_jet_add_const(t1, in[k], -f->centre[r][k], V, d);
            fc_jet_square(t2, t1, V, d);
            fc_jet_axpy(out[r], f->half_inv_var[r][k], t2, V, d);
        }
        if (out[r][0] < lowest)
            lowest = out[r][0];
    }
    /* the shift by the lowest exponent is a constant factor: exact, no underflow */
    fc_jet_zero(t1, V, d);
    for (int r = 0; r < M; r++) {
        fc_jet_scale(out[r], out[r], FC_R(-1), V, d);
        fc_jet_add_const(out[r], out[r], lowest, V, d);
        fc_jet_exp(out[r], out[r], V, d);
        fc_jet_add(t1, t1, out[r], V, d);
    }
    fc_jet_recip(t1, t1, V, d);
    for (int r = 0; r < M; r++)
        fc_jet_mul(out[r], out[r], t1, V, d);
}

/* out = sum_m (theta_m + dtheta_m) phi_m, with dtheta_m the jet variable
 * var0 + m (var0 < 0: theta is a constant here). */
static void estimate_jet(const jets *w, fc_real *out, const fc_real *theta, fc_real *const *phi,
                         int M, int var0, int d)
{
    const int V = w->V;
    fc_real *t1 = J(w, G_TMP, 6);
    fc_jet_zero(out, V, d);
    for (int m = 0; m < M; m++) {
        fc_jet_axpy(out, theta[m], phi[m], V, d);
        if (var0 >= 0 && d >= 1) {
            fc_jet_var(t1, FC_R(0), var0 + m, V, d);
            fc_jet_mul(t1, t1, phi[m], V, d);
            fc_jet_add(out, out, t1, V, d);
        }
    }
}

/* out = sum_m gamma phi_m d(alpha)/d(theta_m): the derivative along Gamma phi. */
static void contract_theta(const jets *w, fc_real *out, const fc_real *alpha, fc_real *const *phi,
                           int M, int var0, fc_real gamma, int d)
{
    const int V = w->V;
    fc_real *t1 = J(w, G_TMP, 6);
    fc_jet_zero(out, V, d);
    for (int m = 0; m < M; m++) {
        fc_jet_partial(t1, alpha, var0 + m, V, d + 1);
        fc_jet_mul(t1, t1, phi[m], V, d);
        fc_jet_axpy(out, gamma, t1, V, d);
    }
}

/* y += s a b */
static void add_prod(const jets *w, fc_real *y, fc_real s, const fc_real *a, const fc_real *b, int d)
{
    fc_real *t = J(w, G_TMP, 5);
    fc_jet_mul(t, a, b, w->V, d);
    fc_jet_axpy(y, s, t, w->V, d);
}

static fc_status check_inputs(const fc_agent *a, const fc_real *x, const fc_real *x_nb, const fc_real *a_nb,
                        fc_real mu, const fc_real *yr)
{
    const int n = a->cfg.order, B = a->cfg.n_slots;
    for (int l = 0; l < n; l++)
        if (!FC_IS_FINITE(x[l]))
            return FC_E_NONFINITE_INPUT;
    for (int b = 0; b < B; b++) {
        if (!FC_IS_FINITE(a_nb[b]) || a_nb[b] < FC_R(0))
            return FC_E_AGENT_WEIGHT;
        for (int l = 0; l < n; l++)
            if (!FC_IS_FINITE(x_nb[b * n + l]))
                return FC_E_NONFINITE_INPUT;
    }
    if (!FC_IS_FINITE(mu) || mu < FC_R(0))
        return FC_E_AGENT_MU;
    if (mu > FC_R(0))
        for (int k = 0; k <= n; k++)
            if (!FC_IS_FINITE(yr[k]))
                return FC_E_NONFINITE_INPUT;
    return FC_OK;
}

/* ------------------------------------------------------------------ eval */

fc_status fc_agent_eval(const fc_agent *a, const fc_real *x, const fc_real *x_nb,
                        const fc_real *a_nb, fc_real mu, const fc_real *yr, fc_real *work,
                        size_t work_len, fc_agent_output *out)
{
    if (!a || !x || !out || !work)
        return FC_E_NULL;
    if (a->cfg.order < 1 || a->cfg.order > FC_MAX_ORDER || a->cfg.n_slots < 0 ||
        a->cfg.n_slots > FC_MAX_NEIGHBOURS || a->jet_stride < 1)
        return FC_E_AGENT_ORDER; /* never initialised, or a failed init */
    if ((a->cfg.n_slots > 0 && (!x_nb || !a_nb)) || (mu > FC_R(0) && !yr))
        return FC_E_NULL;
    if (work_len < fc_agent_workspace_size(a))
        return FC_E_WORKSPACE;
    fc_status st = check_inputs(a, x, x_nb, a_nb, mu, yr);
    if (st != FC_OK)
        return st;

    const fc_agent_config *c = &a->cfg;
    const int n = c->order, B = c->n_slots, V = a->n_vars, D = n - 1;
    jets w;
    w.base = work;
    w.stride = a->jet_stride;
    w.V = V;
    w.n = n;
    w.B = B;
    for (int g = 0, s = 0; g < G_COUNT; g++) {
        w.start[g] = s;
        s += group_len(g, n, B);
    }
    fc_real abar_sum = FC_R(0);
    for (int b = 0; b < B; b++)
        abar_sum += a_nb[b];

    /* ---- seeds, at degree D */
    for (int l = 0; l < n; l++) {
        if (a->var_x[l] >= 0)
            fc_jet_var(J(&w, G_X, l), x[l], a->var_x[l], V, D);
        else
            fc_jet_const(J(&w, G_X, l), x[l], V, D);
        if (a->var_lam[l] >= 0)
            fc_jet_var(J(&w, G_LAM, l), a->lambda[l], a->var_lam[l], V, D);
        else
            fc_jet_const(J(&w, G_LAM, l), a->lambda[l], V, D);
        for (int b = 0; b < B; b++) {
            const fc_real xv = x_nb[b * n + l];
            if (a->var_xb[b][l] >= 0)
                fc_jet_var(JB(&w, G_XB, b, l), xv, a->var_xb[b][l], V, D);
            else
                fc_jet_const(JB(&w, G_XB, b, l), xv, V, D);
        }
    }
    /* the reference as a Taylor polynomial in t: y_r(t), y_r'(t) */
    fc_real *Y0 = J(&w, G_Y, 0), *Y1 = J(&w, G_Y, 1);
    fc_jet_zero(Y0, V, D);
    fc_jet_zero(Y1, V, D);
    if (mu > FC_R(0)) {
        Y0[0] = yr[0];
        Y1[0] = yr[1];
        const int t = a->var_t;
        if (t >= 0) {
            const fc_real inv_fact[4] = {FC_R(1), FC_R(1), FC_R(0.5), FC_R(1) / FC_R(6)};
            for (int k = 1; k <= D; k++) {
                int idx = (k == 1) ? fc_jet_index1(V, t)
                          : (k == 2) ? fc_jet_index2(V, t, t) : fc_jet_index3(V, t, t, t);
                Y0[idx] = yr[k] * inv_fact[k];
                Y1[idx] = yr[k + 1] * inv_fact[k];
            }
        }
    }
    /* x_{l+1}^{p_l} for own and neighbour states */
    for (int l = 0; l < n - 1; l++) {
        fc_jet_powi(J(&w, G_XPOW, l), J(&w, G_X, l + 1), c->power[l], V, D);
        for (int b = 0; b < B; b++)
            fc_jet_powi(JB(&w, G_XBPOW, b, l), JB(&w, G_XB, b, l + 1), c->power[l], V, D);
    }

    fc_real *T0 = J(&w, G_TMP, 0), *T1 = J(&w, G_TMP, 1), *T2 = J(&w, G_TMP, 2);
    fc_real *T3 = J(&w, G_TMP, 3), *T4 = J(&w, G_TMP, 4);
    fc_real *ALPHA = J(&w, G_ALPHA, 0);
    fc_real *phi_ptr[FC_MAX_RULES];
    fc_real *in_ptr[FC_MAX_ORDER];
    fc_real dk[4];

    /* ---- stage 1, degree D */
    {
        const int d = D;
        fc_real *E = J(&w, G_E, 0);
        fc_jet_zero(E, V, d);
        fc_jet_axpy(E, abar_sum + mu, J(&w, G_X, 0), V, d);
        for (int b = 0; b < B; b++)
            fc_jet_axpy(E, -a_nb[b], JB(&w, G_XB, b, 0), V, d);
        fc_jet_axpy(E, -mu, Y0, V, d);
        /* s1 = sqrt(e1^2 + eta1^2) */
        fc_jet_square(T0, E, V, d);
        fc_jet_add_const(T0, T0, c->eta[0] * c->eta[0], V, d);
        fc_jet_sqrt(T1, T0, V, d);
        /* lambda_dot_1 = chi e1^2 / s1 */
        fc_jet_square(T0, E, V, d);
        fc_jet_div(J(&w, G_LAMDOT, 0), T0, T1, V, d);
        fc_jet_scale(J(&w, G_LAMDOT, 0), J(&w, G_LAMDOT, 0), c->chi[0], V, d);
        /* alphabar_1 */
        fc_real *AB = T2;
        fc_jet_zero(AB, V, d);
        fc_jet_axpy(AB, -c->c[0], E, V, d);
        fc_jet_axpy(AB, mu, Y1, V, d);
        fc_jet_div(T3, E, T1, V, d); /* e1 / s1 */
        add_prod(&w, AB, FC_R(-1), T3, J(&w, G_LAM, 0), d);
        fc_jet_scale(T3, E, c->eps_bar[0] / c->kappa, V, d);
        fc_jet_tanh(T3, T3, V, d);
        fc_jet_axpy(AB, -c->eps_bar[0], T3, V, d);
        fc_jet_zero(J(&w, G_F, 0), V, d);
        if (c->has_fls[0]) {
            const int M = c->fls[0].n_rules;
            for (int m = 0; m < M; m++)
                phi_ptr[m] = JPHI(&w, 0, m);
            in_ptr[0] = J(&w, G_X, 0);
            fuzzy_jets(&w, &c->fls[0], in_ptr, phi_ptr, d);
            estimate_jet(&w, J(&w, G_F, 0), a->theta[0], phi_ptr, M, a->var_th[0], d);
            fc_jet_sub(AB, AB, J(&w, G_F, 0), V, d);
            fc_jet_copy(J(&w, G_OMEGA, 0), E, V, d);
        }
        for (int b = 0; b < B; b++)
            fc_jet_zero(JB(&w, G_OMEGAB, b, 0), V, d);
        out->e[0] = E[0];
        out->abar[0] = AB[0];
        out->lambda_dot[0] = J(&w, G_LAMDOT, 0)[0];
        if (n >= 2) {
            root_derivs(c, c->power[0], AB[0], dk);
            fc_jet_compose(ALPHA, AB, dk, V, d);
            out->alpha[0] = ALPHA[0];
        }
    }

    /* ---- stages 2..n, stage q at degree n - q; index s = q - 1 (0-based) */
    for (int s = 1; s < n; s++) {
        const int d = n - 1 - s; /* degree of this stage; alpha_{s} (0-based s-1) has d + 1 */
        /* partials of alpha_{q-1} */
        for (int l = 0; l < s; l++) {
            fc_jet_partial(J(&w, G_PX, l), ALPHA, a->var_x[l], V, d + 1);
            fc_jet_partial(J(&w, G_PL, l), ALPHA, a->var_lam[l], V, d + 1);
            for (int b = 0; b < B; b++)
                fc_jet_partial(JB(&w, G_PXB, b, l), ALPHA, a->var_xb[b][l], V, d + 1);
            if (c->has_fls[l]) {
                for (int m = 0; m < c->fls[l].n_rules; m++)
                    phi_ptr[m] = JPHI(&w, l, m);
                contract_theta(&w, JCT(&w, s - 1, l), ALPHA, phi_ptr, c->fls[l].n_rules,
                               a->var_th[l], c->gamma[l], d);
                if (l <= s - 2)
                    for (int b = 0; b < B; b++) {
                        for (int m = 0; m < c->fls[l].n_rules; m++)
                            phi_ptr[m] = JPHIB(&w, b, l, m);
                        contract_theta(&w, JCTB(&w, s - 1, b, l), ALPHA, phi_ptr,
                                       c->fls[l].n_rules, a->var_thb[b][l], c->gamma_nb[l], d);
                    }
            }
        }
        fc_jet_partial(J(&w, G_PT, 0), ALPHA, a->var_t, V, d + 1);

        /* e_q = x_q - alpha_{q-1} */
        fc_real *E = J(&w, G_E, s);
        fc_jet_sub(E, J(&w, G_X, s), ALPHA, V, d);

        /* varphi^2 */
        fc_real *PHI2 = T0;
        fc_jet_const(PHI2, FC_R(1), V, d);
        for (int l = 0; l < s; l++) {
            add_prod(&w, PHI2, FC_R(1), J(&w, G_PX, l), J(&w, G_PX, l), d);
            for (int b = 0; b < B; b++)
                add_prod(&w, PHI2, FC_R(1), JB(&w, G_PXB, b, l), JB(&w, G_PXB, b, l), d);
        }

        /* tuning scalars to stage q */
        for (int l = 0; l < s; l++) {
            if (!c->has_fls[l])
                continue;
            add_prod(&w, J(&w, G_OMEGA, l), FC_R(-1), J(&w, G_PX, l), E, d);
            for (int b = 0; b < B; b++)
                add_prod(&w, JB(&w, G_OMEGAB, b, l), FC_R(-1), JB(&w, G_PXB, b, l), E, d);
        }
        for (int b = 0; b < B; b++)
            fc_jet_zero(JB(&w, G_OMEGAB, b, s), V, d);

        /* neighbour estimates of step q-1, first needed here */
        for (int b = 0; b < B; b++) {
            fc_jet_zero(JB(&w, G_FB, b, s - 1), V, d);
            if (!c->has_fls[s - 1])
                continue;
            const int M = c->fls[s - 1].n_rules;
            for (int m = 0; m < M; m++)
                phi_ptr[m] = JPHIB(&w, b, s - 1, m);
            for (int k = 0; k < s; k++)
                in_ptr[k] = JB(&w, G_XB, b, k);
            fuzzy_jets(&w, &c->fls[s - 1], in_ptr, phi_ptr, d);
            estimate_jet(&w, JB(&w, G_FB, b, s - 1), a->theta_nb[b][s - 1], phi_ptr, M,
                         a->var_thb[b][s - 1], d);
        }

        /* K_q */
        fc_real *K = T1;
        fc_jet_copy(K, J(&w, G_PT, 0), V, d);
        for (int l = 0; l < s; l++) {
            fc_jet_add(T3, J(&w, G_XPOW, l), J(&w, G_F, l), V, d);
            add_prod(&w, K, FC_R(1), J(&w, G_PX, l), T3, d);
            add_prod(&w, K, FC_R(1), J(&w, G_PL, l), J(&w, G_LAMDOT, l), d);
            for (int b = 0; b < B; b++) {
                fc_jet_add(T3, JB(&w, G_XBPOW, b, l), JB(&w, G_FB, b, l), V, d);
                add_prod(&w, K, FC_R(1), JB(&w, G_PXB, b, l), T3, d);
            }
            if (c->has_fls[l]) {
                add_prod(&w, K, FC_R(1), JCT(&w, s - 1, l), J(&w, G_OMEGA, l), d);
                if (l <= s - 2)
                    for (int b = 0; b < B; b++)
                        add_prod(&w, K, FC_R(1), JCTB(&w, s - 1, b, l), JB(&w, G_OMEGAB, b, l), d);
            }
        }
        out->known[s - 1] = K[0];
        /* C_q: cross terms of the tuning functions */
        for (int l = 0; l + 2 <= s; l++) {
            if (!c->has_fls[l])
                continue;
            for (int r = l; r <= s - 2; r++) {
                fc_jet_mul(T3, JCT(&w, r, l), J(&w, G_PX, l), V, d);
                add_prod(&w, K, FC_R(-1), T3, J(&w, G_E, r + 1), d);
            }
            for (int b = 0; b < B; b++)
                for (int r = l + 1; r <= s - 2; r++) {
                    fc_jet_mul(T3, JCTB(&w, r, b, l), JB(&w, G_PXB, b, l), V, d);
                    add_prod(&w, K, FC_R(-1), T3, J(&w, G_E, r + 1), d);
                }
        }

        /* own estimate of step q */
        fc_jet_zero(J(&w, G_F, s), V, d);
        if (c->has_fls[s]) {
            const int M = c->fls[s].n_rules;
            for (int m = 0; m < M; m++)
                phi_ptr[m] = JPHI(&w, s, m);
            for (int k = 0; k <= s; k++)
                in_ptr[k] = J(&w, G_X, k);
            fuzzy_jets(&w, &c->fls[s], in_ptr, phi_ptr, d);
            estimate_jet(&w, J(&w, G_F, s), a->theta[s], phi_ptr, M, a->var_th[s], d);
            fc_jet_copy(J(&w, G_OMEGA, s), E, V, d);
        }

        /* Abar_q */
        const fc_real kq = (fc_real)s * abar_sum + (fc_real)(s + 1);
        fc_real beta = FC_R(0);
        for (int l = 0; l <= s; l++)
            if (c->eps_bar[l] > beta)
                beta = c->eps_bar[l];
        fc_real *AB = T4;
        fc_jet_copy(AB, K, V, d);
        fc_jet_axpy(AB, -c->c[s], E, V, d);
        fc_jet_sub(AB, AB, J(&w, G_F, s), V, d);
        /* - 2^{p-1} e_{q-1} e_q^{p-1} */
        const int pp = c->power[s - 1];
        fc_jet_powi(T3, E, pp - 1, V, d);
        add_prod(&w, AB, -(fc_real)(1L << (pp - 1)), T3, J(&w, G_E, s - 1), d);
        out->phi[s - 1] = FC_SQRT(PHI2[0]); /* the design's varphi, before any cap */
        if (c->phi_max > FC_R(0)) {
            /* varphi_c = varphi / (1 + varphi/phi_max), used wherever varphi enters */
            fc_jet_sqrt(T2, PHI2, V, d);
            fc_jet_scale(T3, T2, FC_R(1) / c->phi_max, V, d);
            fc_jet_add_const(T3, T3, FC_R(1), V, d);
            fc_jet_div(T2, T2, T3, V, d);
            fc_jet_square(PHI2, T2, V, d);
        }
        /* S_q = sqrt(e^2 phi^2 + eta^2) */
        fc_jet_square(T2, E, V, d);
        fc_jet_mul(T3, T2, PHI2, V, d); /* e^2 phi^2 */
        fc_jet_add_const(T2, T3, c->eta[s] * c->eta[s], V, d);
        fc_jet_sqrt(T2, T2, V, d); /* S */
        fc_jet_div(J(&w, G_LAMDOT, s), T3, T2, V, d);
        fc_jet_scale(J(&w, G_LAMDOT, s), J(&w, G_LAMDOT, s), c->chi[s], V, d);
        /* - k e phi^2 lambda / S */
        fc_jet_mul(T3, E, PHI2, V, d);
        fc_jet_div(T3, T3, T2, V, d);
        add_prod(&w, AB, -kq, T3, J(&w, G_LAM, s), d);
        /* - k beta phi tanh(k beta phi e / kappa) */
        fc_jet_sqrt(T2, PHI2, V, d); /* phi */
        fc_jet_mul(T3, T2, E, V, d);
        fc_jet_scale(T3, T3, kq * beta / c->kappa, V, d);
        fc_jet_tanh(T3, T3, V, d);
        add_prod(&w, AB, -kq * beta, T2, T3, d);

        out->e[s] = E[0];
        out->abar[s] = AB[0];
        out->lambda_dot[s] = J(&w, G_LAMDOT, s)[0];
        if (s < n - 1) {
            root_derivs(c, c->power[s], AB[0], dk);
            fc_jet_compose(ALPHA, AB, dk, V, d);
            out->alpha[s] = ALPHA[0];
        }
    }

    /* ---- the control, from degree-0 values */
    const fc_real en = out->e[n - 1];
    const fc_real v = c->m * en - out->abar[n - 1];
    const fc_real ev = en * v;
    out->v = v;
    out->u = -en * v * v / ((FC_R(1) - c->delta) * FC_SQRT(ev * ev + c->p * c->p));
    out->qu = out->u;

    /* ---- every entry the configuration does not use reads 0 */
    for (int l = 0; l < FC_MAX_ORDER; l++) {
        if (l >= n)
            out->e[l] = out->abar[l] = out->lambda_dot[l] = FC_R(0);
        if (l >= n - 1)
            out->alpha[l] = out->phi[l] = out->known[l] = FC_R(0);
        for (int m = 0; m < FC_MAX_RULES; m++) {
            out->theta_dot[l][m] = FC_R(0);
            for (int b = 0; b < FC_MAX_NEIGHBOURS; b++)
                out->theta_nb_dot[b][l][m] = FC_R(0);
        }
    }

    /* ---- adaptive-law rates at the sampled point */
    int finite = FC_IS_FINITE(out->u);
    for (int l = 0; l < n; l++) {
        finite &= FC_IS_FINITE(out->lambda_dot[l]);
        if (!c->has_fls[l])
            continue;
        const fc_real om = J(&w, G_OMEGA, l)[0];
        for (int m = 0; m < c->fls[l].n_rules; m++) {
            out->theta_dot[l][m] = c->gamma[l] * JPHI(&w, l, m)[0] * om;
            finite &= FC_IS_FINITE(out->theta_dot[l][m]);
        }
        if (l <= n - 2)
            for (int b = 0; b < B; b++) {
                const fc_real omb = JB(&w, G_OMEGAB, b, l)[0];
                for (int m = 0; m < c->fls[l].n_rules; m++) {
                    out->theta_nb_dot[b][l][m] = c->gamma_nb[l] * JPHIB(&w, b, l, m)[0] * omb;
                    finite &= FC_IS_FINITE(out->theta_nb_dot[b][l][m]);
                }
            }
    }
    return finite ? FC_OK : FC_E_NONFINITE_RESULT;
}

/* ------------------------------------------------------------------ step */

fc_status fc_agent_step(fc_agent *a, const fc_real *x, const fc_real *x_nb, const fc_real *a_nb,
                        fc_real mu, const fc_real *yr, fc_real dt, fc_real *work, size_t work_len,
                        fc_agent_output *out)
{
    if (!a || !out)
        return FC_E_NULL;
    if (!finite_pos(dt))
        return FC_E_AGENT_DT;
    fc_agent_output *o = out; /* filled in place: no copy of it on the stack */
    fc_status st = fc_agent_eval(a, x, x_nb, a_nb, mu, yr, work, work_len, o);
    if (st != FC_OK)
        return st;
    const fc_agent_config *c = &a->cfg;
    const int n = c->order;
    for (int l = 0; l < n; l++) {
        if (!FC_IS_FINITE(a->lambda[l] + dt * o->lambda_dot[l]))
            return FC_E_NONFINITE_RESULT;
    }
    /* the quantizer leaves its state unchanged when it refuses u, and is the last check */
    st = fc_quantizer_step(&a->quant, o->u, &o->qu);
    if (st != FC_OK)
        return st;
    for (int l = 0; l < n; l++) {
        a->lambda[l] += dt * o->lambda_dot[l];
        if (!c->has_fls[l])
            continue;
        for (int m = 0; m < c->fls[l].n_rules; m++) {
            a->theta[l][m] += dt * o->theta_dot[l][m];
            for (int b = 0; b < c->n_slots; b++)
                a->theta_nb[b][l][m] += dt * o->theta_nb_dot[b][l][m];
        }
    }
    return FC_OK;
}

/* --------------------------------------------------------------- network */

fc_status fc_network_step(fc_agent *agents, int n_agents, int max_slots, const fc_real *x,
                          const int *nb_index, const fc_real *nb_weight, const fc_real *mu,
                          const fc_real *yr, fc_real dt, fc_real *work, size_t work_len,
                          fc_real *u, fc_real *qu, int *failed)
{
    if (failed)
        *failed = -1;
    if (!agents || !x || !mu || !u || !qu || (max_slots > 0 && (!nb_index || !nb_weight)))
        return FC_E_NULL;
    if (n_agents < 1 || max_slots < 0 || max_slots > FC_MAX_NEIGHBOURS)
        return FC_E_NETWORK;
    const int n = agents[0].cfg.order;
    /* validate everything first: a bad network steps no agent */
    for (int i = 0; i < n_agents; i++) {
        if (agents[i].cfg.order != n || agents[i].cfg.n_slots > max_slots)
            return FC_E_NETWORK;
        for (int b = 0; b < agents[i].cfg.n_slots; b++) {
            const int j = nb_index[i * max_slots + b];
            if (j < 0 || j >= n_agents || j == i)
                return FC_E_NETWORK;
        }
        if (work_len < fc_agent_workspace_size(&agents[i]))
            return FC_E_WORKSPACE;
    }
    fc_real x_nb[FC_MAX_NEIGHBOURS * FC_MAX_ORDER];
    fc_agent_output o;
    for (int i = 0; i < n_agents; i++) {
        const int B = agents[i].cfg.n_slots;
        for (int b = 0; b < B; b++) {
            const int j = nb_index[i * max_slots + b];
            for (int l = 0; l < n; l++)
                x_nb[b * n + l] = x[j * n + l];
        }
        fc_status st = fc_agent_step(&agents[i], &x[i * n], x_nb, &nb_weight[i * max_slots],
                                     mu[i], yr, dt, work, work_len, &o);
        if (st != FC_OK) {
            if (failed)
                *failed = i;
            return st;
        }
        u[i] = o.u;
        qu[i] = o.qu;
    }
    return FC_OK;
}
