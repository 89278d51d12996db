/* fc_agent_kernel.h - what fc_agent.c and the two evaluation kernels share (private).
 *
 * fc_agent_eval validates the instance and the inputs, then calls one kernel;
 * a kernel fills the design quantities of *out (every used entry; the caller
 * has cleared the rest) and returns FC_OK or the first failure. */
#ifndef PYFC_FC_AGENT_KERNEL_H
#define PYFC_FC_AGENT_KERNEL_H

#include "pyfc/fc_agent.h"
#include "fc_math.h"

/* Derives the jet variables, n_vars, jet_stride and n_jets of the jets kernel. */
void fc_jets_layout(fc_agent *a, const fc_agent_config *cfg);

/* The truncated-Taylor-jet kernel: any configuration (fc_agent_jets.c). */
fc_status fc_kernel_jets(const fc_agent *a, const fc_real *x, const fc_real *x_nb,
                         const fc_real *a_nb, fc_real mu, const fc_real *yr, fc_real *work,
                         fc_agent_output *out);

/* The closed-form kernel: no basis before the last step (fc_agent_closed.c).
 * It also checks that u and the rates are finite (FC_E_NONFINITE_RESULT), which
 * fc_agent_eval does after the jets kernel. */
fc_status fc_kernel_closed(const fc_agent *a, const fc_real *x, const fc_real *x_nb,
                           const fc_real *a_nb, fc_real mu, const fc_real *yr,
                           fc_agent_output *out);

/* g^(k)(z) for k = 0..order (<= 3; higher entries 0) of the odd root
 * alpha_{l+1} = g(alphabar_{l+1}) with power p_{l+1} (exact or smoothed per
 * root_mode), as derivatives in z. */
void fc_root_derivs(const fc_agent *a, int l, fc_real z, int order, fc_real dk[4]);

/* k_q = (q-1) sum_b a_b + q of stage q = s + 1 (spec §6 #3) */
static inline fc_real fc_stage_gain(int s, fc_real abar_sum)
{
    return (fc_real)s * abar_sum + (fc_real)(s + 1);
}

/* v and u (spec (50)) from e_n and Abar_n; qu = u until the quantizer runs.
 * Inline: a call at the end of the last stage spills what lives across it. */
static inline void fc_control_law(const fc_agent_config *c, fc_real en, fc_real abar_n, fc_agent_output *out)
{
    const fc_real v = c->m * en - abar_n;
    const fc_real ev = en * v;
    out->v = v;
    out->u = -en * v * v / ((FC_R(1) - c->delta) * FC_SQRT(ev * ev + c->p * c->p));
    out->qu = out->u;
}

#endif /* PYFC_FC_AGENT_KERNEL_H */
