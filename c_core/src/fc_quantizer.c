/* fc_quantizer.c - hysteresis and logarithmic quantizers on precomputed tables. */
#include "pyfc/fc_quantizer.h"
#include "fc_math.h"

fc_status fc_quantizer_init(fc_quantizer *q, const fc_quantizer_config *cfg)
{
    if (!q || !cfg)
        return FC_E_NULL;
    if (cfg->kind != FC_QUANT_NONE && cfg->kind != FC_QUANT_LOG && cfg->kind != FC_QUANT_HYSTERESIS)
        return FC_E_QUANT_KIND;
    if (cfg->reading != FC_HYST_RELAY && cfg->reading != FC_HYST_LITERAL)
        return FC_E_QUANT_READING;
    if (!FC_IS_FINITE(cfg->u_min) || !(cfg->u_min >= FC_R(2) * FC_REAL_MIN)) /* thresholds stay normal */
        return FC_E_QUANT_UMIN;
    if (!FC_IS_FINITE(cfg->rho) || !(cfg->rho > FC_R(0)) || !(cfg->rho < FC_R(1)))
        return FC_E_QUANT_RHO;
    if (cfg->n_levels < 1 || cfg->n_levels > FC_QUANT_MAX_LEVELS)
        return FC_E_QUANT_LEVELS;

    const int K = cfg->n_levels;
    const fc_real delta = (FC_R(1) - cfg->rho) / (FC_R(1) + cfg->rho);
    /* Check first, write after: a failed init leaves *q as it was. The
     * thresholds u_1/(1+delta) < u_1 < u_1/(1-delta) < u_2 < ... must stay
     * finite and strictly increasing in fc_real. */
    fc_real prev = cfg->u_min / (FC_R(1) + delta);
    for (int k = 1; k <= K; k++) {
        const fc_real uk = FC_POW(cfg->rho, FC_R(1 - k)) * cfg->u_min;
        const fc_real top = uk / (FC_R(1) - delta);
        if (!FC_IS_FINITE(top) || !(uk > prev) || !(top > uk) || !(uk * (FC_R(1) + delta) > uk))
            return FC_E_QUANT_OVERFLOW;
        prev = top;
    }

    q->cfg = *cfg;
    q->delta = delta;
    q->magnitude[0] = q->rise[0] = q->fall[0] = q->log_upper[0] = FC_R(0);
    for (int k = 1; k <= K; k++) {
        /* pow at init only: the step searches these tables */
        const fc_real uk = FC_POW(cfg->rho, FC_R(1 - k)) * cfg->u_min;
        q->magnitude[2 * k - 1] = uk;
        q->magnitude[2 * k] = uk * (FC_R(1) + delta);
        q->rise[2 * k - 1] = uk;
        q->rise[2 * k] = uk / (FC_R(1) - delta);
        q->log_upper[k] = q->rise[2 * k];
    }
    /* Adjacent bands meet at one threshold: u_k/(1-delta), which equals
     * u_{k+1}/(1+delta) in exact arithmetic. So the falling column is the
     * rising one shifted by a code, below u_1/(1+delta). */
    q->fall[1] = cfg->u_min / (FC_R(1) + delta);
    for (int c = 2; c <= 2 * K; c++)
        q->fall[c] = q->rise[c - 1];
    q->u_max = q->log_upper[K];
    fc_quantizer_reset(q);
    return FC_OK;
}

void fc_quantizer_reset(fc_quantizer *q)
{
    if (!q)
        return;
    q->last_u = FC_R(0);
    q->last_code = 0;
}

/* Largest c in 1..n with t[c] < a, or 0 when there is none (t strictly increasing). */
static int count_below(const fc_real *t, int n, fc_real a)
{
    int lo = 0, hi = n; /* invariant: t[lo] < a (or lo = 0), t[c] >= a for c > hi */
    while (lo < hi) {
        int mid = (lo + hi + 1) / 2;
        if (t[mid] < a)
            lo = mid;
        else
            hi = mid - 1;
    }
    return lo;
}

/* The smallest level k with a <= log_upper[k], or 0 for the dead zone. */
static int log_code(const fc_quantizer *q, fc_real a)
{
    if (a <= q->fall[1]) /* u_min / (1 + delta) */
        return 0;
    int k = count_below(q->log_upper, q->cfg.n_levels, a) + 1;
    return 2 * k - 1;
}

static int hysteresis_code(const fc_quantizer *q, fc_real u, fc_real a)
{
    const int n = 2 * q->cfg.n_levels;
    const int rising = count_below(q->rise, n, a);
    /* the falling column is silent exactly at u_min/(1+delta) */
    const int falling = (a == q->fall[1]) ? -1 : count_below(q->fall, n, a);
    const int same_side = (q->last_code == 0) || ((q->last_code > 0) == (u > FC_R(0)));
    const int last = q->last_code < 0 ? -q->last_code : q->last_code;
    /* s = sgn(u)(u - u_prev), the sampled d|u|/dt */
    const fc_real s = (u > FC_R(0)) ? (u - q->last_u) : (q->last_u - u);

    if (q->cfg.reading == FC_HYST_RELAY && same_side && (last == rising || last == falling))
        return last;
    if (s > FC_R(0))
        return rising;
    if (s < FC_R(0))
        /* Exactly at u_min/(1+delta) the falling column is silent. The spec's
         * literal reading holds there, but a held level breaks the sector
         * bound |q - u| <= u_min (after a fall from far above); the rising
         * column's 0 is the only admissible output, in both readings. */
        return falling >= 0 ? falling : rising;
    return last; /* unchanged input: hold */
}

fc_status fc_quantizer_step(fc_quantizer *q, fc_real u, fc_real *out)
{
    if (!q || !out)
        return FC_E_NULL;
    if (!(q->cfg.u_min >= FC_R(2) * FC_REAL_MIN)) /* init guarantees it: a zeroed instance fails */
        return FC_E_NOT_INITIALISED;
    if (!FC_IS_FINITE(u))
        return FC_E_NONFINITE_INPUT;
    if (q->cfg.kind == FC_QUANT_NONE) {
        q->last_u = u;
        *out = u;
        return FC_OK;
    }
    const fc_real a = FC_FABS(u);
    if (a > q->u_max)
        return FC_E_QUANT_RANGE;
    int code = 0;
    if (a > FC_R(0))
        code = (q->cfg.kind == FC_QUANT_LOG) ? log_code(q, a) : hysteresis_code(q, u, a);
    const int signed_code = (u < FC_R(0)) ? -code : code;
    q->last_u = u;
    q->last_code = signed_code;
    *out = (u < FC_R(0)) ? -q->magnitude[code] : q->magnitude[code];
    return FC_OK;
}

fc_status fc_quantizer_run(fc_quantizer *q, const fc_real *u, fc_real *out, size_t n,
                           size_t *n_done)
{
    if (!q || (n > 0 && (!u || !out)))
        return FC_E_NULL;
    size_t i = 0;
    fc_status st = FC_OK;
    for (; i < n; i++) {
        st = fc_quantizer_step(q, u[i], &out[i]);
        if (st != FC_OK)
            break;
    }
    if (n_done)
        *n_done = i;
    return st;
}

int fc_quantizer_last_code(const fc_quantizer *q)
{
    return q ? q->last_code : 0;
}
