/* fc_agent.c - init, reset, eval and step of one agent, and the network step.
 * The design itself is evaluated by one of two kernels (fc_agent_kernel.h). */
#include "fc_agent_kernel.h"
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
    if (c->kernel != FC_KERNEL_AUTO && c->kernel != FC_KERNEL_JETS && c->kernel != FC_KERNEL_CLOSED)
        return FC_E_AGENT_KERNEL;
    if (c->kernel == FC_KERNEL_CLOSED && !fc_agent_closed_form_applies(c))
        return FC_E_AGENT_KERNEL;
    if (!finite_pos(c->root_eps)) /* also the exact root's fallback at alphabar = 0 */
        return FC_E_AGENT_ROOT_EPS;
    if (!FC_IS_FINITE(c->phi_max) || c->phi_max < FC_R(0))
        return FC_E_AGENT_PHI_MAX;
    if (!FC_IS_FINITE(c->state_resolution) || c->state_resolution < FC_R(0))
        return FC_E_AGENT_RESOLUTION;
    if (!FC_IS_FINITE(c->gain_bound) || c->gain_bound < FC_R(0))
        return FC_E_AGENT_GAIN_BOUND;
    if (!FC_IS_FINITE(c->theta_max) || c->theta_max < FC_R(0))
        return FC_E_AGENT_THETA_MAX;
    if (!FC_IS_FINITE(c->root_slope_eps) || c->root_slope_eps < FC_R(0))
        return FC_E_AGENT_SLOPE_EPS;
    if (c->theta_max > FC_R(0))
        for (int q = 0; q < n; q++)
            for (int w = 0; c->has_fls[q] && w < c->fls[q].n_rules; w++)
                if (FC_FABS(c->theta0[q][w]) > c->theta_max)
                    return FC_E_AGENT_THETA_MAX;
    return FC_OK;
}

/* 2^(p - 1) for an odd power p in 1..FC_MAX_POWER */
static fc_real pow2m1(int p) { return (fc_real)(1L << (p - 1)); }

/* The smoothing of each stage's root from state_resolution r (docs/regularisation.md).
 * Stage 1's input alphabar_1 carries the noise k_1 (B + 1) r of e_1 (unit weights, a
 * pin), k_1 its slope in e_1 at the initial estimate; the root is smoothed at
 * FC_ROOT_NOISE_MARGIN times that noise (in w = alphabar / 2^(p-1)). A smoothed root
 * passes on eps^(1/p) / margin of noise, which stage q+1's robust terms amplify by
 * their largest slope G in e_{q+1} (the cap at phi_max, or 1 without it). */
static void derive_root_eps(fc_agent *a, const fc_agent_config *c)
{
    const int n = c->order;
    const fc_real margin = FC_R(FC_ROOT_NOISE_MARGIN), Phi = c->phi_max > FC_R(0) ? c->phi_max : FC_R(1);
    for (int l = 0; l < FC_MAX_ORDER; l++)
        a->root_eps_q[l] = FC_R(0);
    if (c->root_mode != FC_ROOT_EXACT || !(c->state_resolution > FC_R(0)))
        return;
    const fc_real lam0_1 = c->lambda0[0] > FC_R(0) ? c->lambda0[0] : FC_R(0);
    fc_real noise = (c->c[0] + lam0_1 / c->eta[0] + c->eps_bar[0] * c->eps_bar[0] / c->kappa) *
                    (fc_real)(c->n_slots + 1) * c->state_resolution; /* of alphabar_1 */
    for (int l = 0; l < n - 1; l++) {
        const int p = c->power[l];
        if (p == 1) {
            a->root_eps_q[l] = FC_R(0); /* the identity: noise passes unchanged */
        } else {
            const fc_real eps = margin * noise / pow2m1(p);
            a->root_eps_q[l] = eps;
            noise = (p == 3 ? FC_CBRT(eps) : FC_POW(eps, FC_R(1) / (fc_real)p)) / margin; /* of alpha_l */
        }
        /* stage l+2's robust terms, slope in e at the cap */
        const int s = l + 1;
        const fc_real kq = fc_stage_gain(s, (fc_real)c->n_slots);
        const fc_real lam0 = c->lambda0[s] > FC_R(0) ? c->lambda0[s] : FC_R(0);
        noise *= c->c[s] + kq * (lam0 / c->eta[s] + kq * a->beta[s] * a->beta[s] * a->inv_kappa) * Phi * Phi;
    }
}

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

    for (int l = 0; l < FC_MAX_ORDER; l++) {
        const int pl = (l < cfg->order - 1) ? cfg->power[l] : 1;
        a->root_g[l] = FC_R(1) / (fc_real)(1L << (pl - 1));
        a->root_b[l] = FC_R(1) / (fc_real)pl;
        a->root_e[l] = (FC_R(1) - (fc_real)pl) / (FC_R(2) * (fc_real)pl);
        a->beta[l] = FC_R(0);
        for (int k = 0; k <= l && k < cfg->order; k++)
            if (cfg->eps_bar[k] > a->beta[l])
                a->beta[l] = cfg->eps_bar[k];
    }
    a->inv_kappa = FC_R(1) / cfg->kappa;
    a->inv_phi_max = cfg->phi_max > FC_R(0) ? FC_R(1) / cfg->phi_max : FC_R(0);
    derive_root_eps(a, cfg);
    a->kernel = FC_KERNEL_JETS;
    if (cfg->kernel != FC_KERNEL_JETS && fc_agent_closed_form_applies(cfg))
        a->kernel = FC_KERNEL_CLOSED;
    fc_jets_layout(a, cfg);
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
    if (!a || a->kernel == FC_KERNEL_CLOSED)
        return 0;
    return (size_t)a->n_jets * (size_t)a->jet_stride;
}

int fc_agent_closed_form_applies(const fc_agent_config *cfg)
{
    if (!cfg || cfg->order < 1 || cfg->order > FC_MAX_ORDER)
        return 0;
    for (int q = 0; q < cfg->order - 1; q++)
        if (cfg->has_fls[q])
            return 0;
    return 1;
}

/* ------------------------------------------------------------ scalar maps shared by both kernels
 * (fc_control_law is inline in fc_agent_kernel.h) */


/* |w|^(1/p) for w > 0 */
static fc_real root_abs(fc_real w, int p, fc_real b)
{
    return p == 3 ? FC_CBRT(w) : FC_POW(w, b);
}

/* The smoothed root w (w^2 + eps^2)^e, e = (1 - p) / (2p), of step l+1 and its
 * derivatives up to `order` in z (w = z / 2^(p-1)); higher entries 0. */
static void root_smooth(const fc_agent *a, int l, fc_real w, fc_real eps, int order, fc_real dk[4])
{
    const int p = a->cfg.power[l];
    const fc_real g = a->root_g[l], e = a->root_e[l];
    const fc_real w2 = w * w, r = w2 + eps * eps;
    const fc_real P = (p == 3) ? FC_R(1) / FC_CBRT(r) : FC_POW(r, e); /* r^e */
    const fc_real ir = FC_R(1) / r;
    const fc_real B2 = FC_R(3) * r + FC_R(2) * (e - FC_R(1)) * w2;
    dk[0] = w * P;
    dk[1] = dk[2] = dk[3] = FC_R(0);
    if (order >= 1)
        dk[1] = g * P * ir * (r + FC_R(2) * e * w2);
    if (order >= 2)
        dk[2] = g * g * FC_R(2) * e * w * P * ir * ir * B2;
    if (order >= 3)
        dk[3] = g * g * g * FC_R(2) * e * P * ir * ir * ir *
                ((r + FC_R(2) * (e - FC_R(2)) * w2) * B2 + (FC_R(4) * e + FC_R(2)) * w2 * r);
}

/* g^(k)(w) for k = 0..order (<= 3) of the root of step l+1 in w = z / 2^(p-1),
 * times the chain factor (1/2^(p-1))^k, so that dk are derivatives in z. */
void fc_root_derivs(const fc_agent *a, int l, fc_real z, int order, fc_real dk[4])
{
    const int p = a->cfg.power[l];
    /* cppcheck-suppress ctuArrayIndex ; false positive: every caller passes fc_real dk[4], cppcheck 2.10's
     * whole-program pass takes the size of another array of the callers' files */
    dk[2] = dk[3] = FC_R(0);
    if (p == 1) {
        dk[0] = z;
        dk[1] = FC_R(1);
        return;
    }
    const fc_real g = a->root_g[l], b = a->root_b[l];
    const fc_real w = z * g;
    /* The exact root's slope is infinite at w = 0. With state_resolution, the root
     * is smoothed at the noise of its input (root_eps_q); without, only w = 0 exactly
     * (an agent with no information at all: no live neighbour and not pinned) takes
     * the smoothed root's value (also 0) and finite derivatives. With root_slope_eps,
     * the derivatives are those of the root smoothed at the larger of the two scales
     * while the value stays as just said (docs/regularisation.md). */
    const fc_real eps = a->root_eps_q[l] > FC_R(0) ? a->root_eps_q[l] : a->cfg.root_eps;
    const fc_real slope_eps = a->cfg.root_slope_eps > a->root_eps_q[l] ? a->cfg.root_slope_eps : FC_R(0);
    if (a->cfg.root_mode == FC_ROOT_EXACT && slope_eps > FC_R(0)) {
        fc_real value[4];
        if (a->root_eps_q[l] > FC_R(0))
            root_smooth(a, l, w, a->root_eps_q[l], 0, value);
        else
            value[0] = w > FC_R(0) ? root_abs(w, p, b) : w < FC_R(0) ? -root_abs(-w, p, b) : FC_R(0);
        root_smooth(a, l, w, slope_eps, order, dk);
        dk[0] = value[0];
        return;
    }
    if (a->cfg.root_mode == FC_ROOT_EXACT && a->root_eps_q[l] == FC_R(0) && w != FC_R(0)) {
        const fc_real aw = FC_FABS(w), sg = (w > FC_R(0)) ? FC_R(1) : FC_R(-1);
        const fc_real A = root_abs(aw, p, b); /* |w|^(1/p) */
        const fc_real i1 = FC_R(1) / aw;
        dk[0] = sg * A;
        dk[1] = g * b * A * i1;
        if (order >= 2)
            dk[2] = g * g * b * (b - FC_R(1)) * sg * A * i1 * i1;
        if (order >= 3)
            dk[3] = g * g * g * b * (b - FC_R(1)) * (b - FC_R(2)) * A * i1 * i1 * i1;
        return;
    }
    root_smooth(a, l, w, eps, order, dk);
}

/* v * 0 is 0 exactly when v is finite: one test for a whole input vector; four
 * entries per pass (the order of the sum cannot change 0 or NaN) */
static inline fc_real zero_sum(fc_real z, const fc_real *v, int len)
{
    const fc_real *end = v + len;
    if (len % 2 != 0)
        z += *v++ * FC_R(0);
    if ((len / 2) % 2 != 0) {
        z += v[0] * FC_R(0) + v[1] * FC_R(0);
        v += 2;
    }
    for (; v < end; v += 4)
        z += (v[0] * FC_R(0) + v[1] * FC_R(0)) + (v[2] * FC_R(0) + v[3] * FC_R(0));
    return z;
}

static fc_status check_inputs(const fc_agent *a, const fc_real *x, const fc_real *x_nb, const fc_real *a_nb,
                              fc_real mu, const fc_real *yr)
{
    const int n = a->cfg.order, B = a->cfg.n_slots;
    fc_real z = zero_sum(FC_R(0), x, n);
    if (z != FC_R(0))
        return FC_E_NONFINITE_INPUT;
    for (int b = 0; b < B; b++)
        if (!(a_nb[b] >= FC_R(0) && a_nb[b] <= FC_REAL_MAX))
            return FC_E_AGENT_WEIGHT;
    z = zero_sum(z, x_nb, B * n);
    if (z != FC_R(0))
        return FC_E_NONFINITE_INPUT;
    if (!(mu >= FC_R(0) && mu <= FC_REAL_MAX))
        return FC_E_AGENT_MU;
    if (mu > FC_R(0))
        z = zero_sum(z, yr, n + 1);
    return z == FC_R(0) ? FC_OK : FC_E_NONFINITE_INPUT;
}

/* ------------------------------------------------------------------ eval */

/* 0 past the order in the per-step arrays; the rate arrays are written only
 * within the configuration (clearing all of theta_nb_dot would cost more than
 * the closed-form step itself) */
static void clear_unused(const fc_agent_config *c, fc_agent_output *out)
{
    const int n = c->order;
    for (int l = 0; l < FC_MAX_ORDER; l++) {
        if (l >= n)
            out->e[l] = out->abar[l] = out->lambda_dot[l] = FC_R(0);
        if (l >= n - 1)
            out->alpha[l] = out->phi[l] = out->known[l] = FC_R(0);
    }
}

/* every rate the Euler step will apply, and u: r * 0 is 0 exactly when r is finite */
static int rates_finite(const fc_agent_config *c, const fc_agent_output *out)
{
    const int n = c->order;
    fc_real z = out->u * FC_R(0);
    for (int l = 0; l < n; l++) {
        z += out->lambda_dot[l] * FC_R(0);
        if (!c->has_fls[l])
            continue;
        const int M = c->fls[l].n_rules;
        for (int m = 0; m < M; m++)
            z += out->theta_dot[l][m] * FC_R(0);
        if (l <= n - 2)
            for (int b = 0; b < c->n_slots; b++)
                for (int m = 0; m < M; m++)
                    z += out->theta_nb_dot[b][l][m] * FC_R(0);
    }
    return z == FC_R(0);
}

fc_status fc_agent_eval(const fc_agent *a, const fc_real *x, const fc_real *x_nb,
                        const fc_real *a_nb, fc_real mu, const fc_real *yr, fc_real *work,
                        size_t work_len, fc_agent_output *out)
{
    if (!a || !x || !out)
        return FC_E_NULL;
    if (a->cfg.order < 1 || a->cfg.order > FC_MAX_ORDER || a->cfg.n_slots < 0 ||
        a->cfg.n_slots > FC_MAX_NEIGHBOURS || a->jet_stride < 1 ||
        (a->kernel != FC_KERNEL_JETS && a->kernel != FC_KERNEL_CLOSED))
        return FC_E_AGENT_ORDER; /* never initialised, or a failed init */
    if ((a->cfg.n_slots > 0 && (!x_nb || !a_nb)) || (mu > FC_R(0) && !yr))
        return FC_E_NULL;
    const size_t need = fc_agent_workspace_size(a);
    if (need > 0 && !work)
        return FC_E_NULL;
    if (work_len < need)
        return FC_E_WORKSPACE;
    fc_status st = check_inputs(a, x, x_nb, a_nb, mu, yr);
    if (st != FC_OK)
        return st;
    if (a->kernel == FC_KERNEL_CLOSED) /* clears and checks its own: it knows n on each path */
        return fc_kernel_closed(a, x, x_nb, a_nb, mu, yr, out);
    clear_unused(&a->cfg, out);
    st = fc_kernel_jets(a, x, x_nb, a_nb, mu, yr, work, out);
    if (st != FC_OK)
        return st;
    return rates_finite(&a->cfg, out) ? FC_OK : FC_E_NONFINITE_RESULT;
}
/* ------------------------------------------------------------------ step */

/* The sampled-loop gain bound (docs/regularisation.md): stage q's error obeys
 * e_q' ~ -g_q S_q e_q, with S_q its slope in e_q and g_q the gain of the layer it
 * drives: x_{q+1}^p ~ Abar_q / 2^(p-1) below the last stage, q(u) ~ u = -v / (1 - delta)
 * at it (and A = sum a_b + mu times that for stage 1, through e_1). Sampled at dt, the
 * stage stays well inside its stability limit g S dt < 2 while g S dt <= gain_bound;
 * S grows with lambda_q, which this bounds. */
fc_status fc_agent_lambda_max(const fc_agent *a, const fc_real *a_nb, fc_real mu, fc_real dt,
                              fc_real lambda_max[FC_MAX_ORDER])
{
    if (!a || !lambda_max || (a->cfg.n_slots > 0 && !a_nb))
        return FC_E_NULL;
    if (a->cfg.order < 1 || a->cfg.order > FC_MAX_ORDER || a->cfg.n_slots < 0 || a->cfg.n_slots > FC_MAX_NEIGHBOURS)
        return FC_E_NOT_INITIALISED;
    if (!finite_pos(dt))
        return FC_E_AGENT_DT;
    const fc_agent_config *c = &a->cfg;
    const int n = c->order;
    for (int l = 0; l < FC_MAX_ORDER; l++)
        lambda_max[l] = FC_REAL_MAX;
    if (!(c->gain_bound > FC_R(0)))
        return FC_OK;
    fc_real asum = FC_R(0);
    for (int b = 0; b < c->n_slots; b++)
        asum += a_nb[b];
    const fc_real A = asum + mu, last = FC_R(1) / (FC_R(1) - c->delta);
    if (A > FC_R(0)) { /* stage 1: S_1 = c_1 + lambda_1/eta_1 + eps_bar_1^2/kappa (+ m for n = 1) */
        const fc_real g = n == 1 ? A * last : A / pow2m1(c->power[0]);
        const fc_real rest = c->c[0] + c->eps_bar[0] * c->eps_bar[0] * a->inv_kappa + (n == 1 ? c->m : FC_R(0));
        lambda_max[0] = c->eta[0] * (c->gain_bound / (dt * g) - rest);
    }
    if (c->phi_max > FC_R(0)) /* S_q = c_q (+ m) + k_q (lambda_q/eta_q + k_q beta^2/kappa) phi_max^2 */
        for (int s = 1; s < n; s++) {
            const fc_real kq = fc_stage_gain(s, asum);
            const fc_real g = s == n - 1 ? last : FC_R(1) / pow2m1(c->power[s]);
            const fc_real rest = c->c[s] + (s == n - 1 ? c->m : FC_R(0));
            lambda_max[s] = c->eta[s] * ((c->gain_bound / (dt * g) - rest) / (kq * c->phi_max * c->phi_max) -
                                         kq * a->beta[s] * a->beta[s] * a->inv_kappa);
        }
    for (int l = 0; l < n; l++)
        if (lambda_max[l] < FC_R(0))
            return FC_E_GAIN_BOUND_DT;
    return FC_OK;
}

/* onto |v| <= bound (bound > 0) */
static fc_real clip(fc_real v, fc_real bound)
{
    return v > bound ? bound : v < -bound ? -bound : v;
}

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
    /* every updated estimate must be finite: r * 0 is 0 exactly when r is finite */
    fc_real z = FC_R(0);
    for (int l = 0; l < n; l++) {
        z += (a->lambda[l] + dt * o->lambda_dot[l]) * FC_R(0);
        for (int m = 0; c->has_fls[l] && m < c->fls[l].n_rules; m++) {
            z += (a->theta[l][m] + dt * o->theta_dot[l][m]) * FC_R(0);
            for (int b = 0; l <= n - 2 && b < c->n_slots; b++)
                z += (a->theta_nb[b][l][m] + dt * o->theta_nb_dot[b][l][m]) * FC_R(0);
        }
    }
    if (z != FC_R(0))
        return FC_E_NONFINITE_RESULT;
    fc_real lam_max[FC_MAX_ORDER];
    st = fc_agent_lambda_max(a, a_nb, mu, dt, lam_max);
    if (st != FC_OK)
        return st;
    /* the quantizer leaves its state unchanged when it refuses u, and is the last check */
    st = fc_quantizer_step(&a->quant, o->u, &o->qu);
    if (st != FC_OK)
        return st;
    const fc_real th_max = c->theta_max;
    for (int l = 0; l < n; l++) {
        /* Euler, then the projection onto the bounds (Krstic et al. 1995, App. E: it keeps
         * the estimates in the set and never increases the Lyapunov derivative) */
        const fc_real lam = a->lambda[l] + dt * o->lambda_dot[l];
        a->lambda[l] = lam > lam_max[l] ? lam_max[l] : lam;
        if (!c->has_fls[l])
            continue;
        for (int m = 0; m < c->fls[l].n_rules; m++) {
            const fc_real th = a->theta[l][m] + dt * o->theta_dot[l][m];
            a->theta[l][m] = th_max > FC_R(0) ? clip(th, th_max) : th;
        }
        if (l <= n - 2) /* the neighbours' estimates of step n are never needed */
            for (int b = 0; b < c->n_slots; b++)
                for (int m = 0; m < c->fls[l].n_rules; m++) {
                    const fc_real th = a->theta_nb[b][l][m] + dt * o->theta_nb_dot[b][l][m];
                    a->theta_nb[b][l][m] = th_max > FC_R(0) ? clip(th, th_max) : th;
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
