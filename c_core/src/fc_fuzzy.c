/* fc_fuzzy.c - normalized Gaussian fuzzy basis and its Jacobian. */
#include "pyfc/fc_fuzzy.h"
#include "fc_math.h"

fc_status fc_fuzzy_init(fc_fuzzy *f, int n_inputs, int n_rules, const fc_real *centres,
                        const fc_real *sigmas)
{
    if (!f || !centres || !sigmas)
        return FC_E_NULL;
    if (n_inputs < 1 || n_inputs > FC_MAX_FLS_INPUTS)
        return FC_E_FUZZY_INPUTS;
    if (n_rules < 1 || n_rules > FC_MAX_RULES)
        return FC_E_FUZZY_RULES;
    for (int i = 0; i < n_rules * n_inputs; i++) {
        if (!FC_IS_FINITE(centres[i]))
            return FC_E_FUZZY_CENTRE;
        /* 1/(2 sigma^2) must stay finite and non-zero, or the rule is degenerate */
        if (!FC_IS_FINITE(sigmas[i]) || !(sigmas[i] > FC_R(0)))
            return FC_E_FUZZY_WIDTH;
        fc_real h = FC_R(0.5) / (sigmas[i] * sigmas[i]);
        if (!FC_IS_FINITE(h) || !(h > FC_R(0)))
            return FC_E_FUZZY_WIDTH;
    }
    f->n_inputs = n_inputs;
    f->n_rules = n_rules;
    for (int w = 0; w < n_rules; w++) {
        for (int k = 0; k < n_inputs; k++) {
            fc_real s = sigmas[w * n_inputs + k];
            f->centre[w][k] = centres[w * n_inputs + k];
            f->half_inv_var[w][k] = FC_R(0.5) / (s * s);
        }
    }
    return FC_OK;
}

fc_status fc_fuzzy_eval(const fc_fuzzy *f, const fc_real *x, fc_real *phi, fc_real *jac)
{
    if (!f || !x || !phi)
        return FC_E_NULL;
    const int n = f->n_inputs, m = f->n_rules;
    if (n < 1 || n > FC_MAX_FLS_INPUTS || m < 1 || m > FC_MAX_RULES)
        return FC_E_NOT_INITIALISED;
    for (int k = 0; k < n; k++)
        if (!FC_IS_FINITE(x[k]))
            return FC_E_NONFINITE_INPUT;

    fc_real expo[FC_MAX_RULES]; /* -log of each rule's product */
    fc_real lowest = FC_REAL_MAX;
    for (int w = 0; w < m; w++) {
        fc_real s = FC_R(0);
        for (int k = 0; k < n; k++) {
            fc_real d = x[k] - f->centre[w][k];
            s += d * d * f->half_inv_var[w][k];
        }
        if (!FC_IS_FINITE(s)) /* |x - c| so large that d^2 overflows */
            return FC_E_FUZZY_OVERFLOW;
        expo[w] = s;
        if (s < lowest)
            lowest = s;
    }
    /* Shift by the lowest exponent: the best rule weighs exp(0) = 1, so the sum is >= 1.
     * Nothing fails past this point, so phi is written in place. */
    fc_real sum = FC_R(0);
    for (int w = 0; w < m; w++) {
        phi[w] = FC_EXP(lowest - expo[w]);
        sum += phi[w];
    }
    const fc_real inv = FC_R(1) / sum;
    for (int w = 0; w < m; w++)
        phi[w] *= inv;

    if (jac) {
        /* d phi_w / d x_k = -phi_w (g_wk - sum_v phi_v g_vk),  g_wk = (x_k - c_wk) / sigma_wk^2 */
        for (int k = 0; k < n; k++) {
            fc_real mean = FC_R(0);
            for (int w = 0; w < m; w++)
                mean += phi[w] * FC_R(2) * (x[k] - f->centre[w][k]) * f->half_inv_var[w][k];
            for (int w = 0; w < m; w++) {
                fc_real g = FC_R(2) * (x[k] - f->centre[w][k]) * f->half_inv_var[w][k];
                jac[w * n + k] = -phi[w] * (g - mean);
            }
        }
    }
    return FC_OK;
}
