/* fc_fuzzy.h - Gaussian fuzzy basis with product inference, normalized.
 *
 *   mu_wk(x_k) = exp(-(x_k - c_wk)^2 / (2 sigma_wk^2))       rule w, input k
 *   phi_w(x)   = prod_k mu_wk(x_k) / sum_v prod_k mu_vk(x_k)
 *
 * Evaluated as a shifted softmax of the exponents, so that far from every
 * centre, where each product underflows, phi is still the exact limit (the
 * nearest rules share the weight) and never NaN. sum_w phi_w = 1 always. */
#ifndef PYFC_FC_FUZZY_H
#define PYFC_FC_FUZZY_H

#include "fc_config.h"
#include "fc_status.h"

typedef struct {
    int n_inputs; /* n, 1..FC_MAX_FLS_INPUTS */
    int n_rules;  /* M, 1..FC_MAX_RULES */
    fc_real centre[FC_MAX_RULES][FC_MAX_FLS_INPUTS];
    fc_real half_inv_var[FC_MAX_RULES][FC_MAX_FLS_INPUTS]; /* 1 / (2 sigma^2), derived */
} fc_fuzzy;

/* centres and sigmas are row-major [n_rules][n_inputs]. */
fc_status fc_fuzzy_init(fc_fuzzy *f, int n_inputs, int n_rules, const fc_real *centres,
                        const fc_real *sigmas);

/* phi[n_rules]; jac[n_rules][n_inputs] = d phi_w / d x_k (row-major), or NULL
 * when the Jacobian is not wanted; neither may overlap x. Outputs are
 * untouched on error. */
fc_status fc_fuzzy_eval(const fc_fuzzy *f, const fc_real *x, fc_real *phi, fc_real *jac);

#endif /* PYFC_FC_FUZZY_H */
