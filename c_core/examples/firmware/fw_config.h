/* fw_config.h - the paper's two examples as fc_agent_config, shared by the
 * firmware (main.c), the host vector generator (host_vectors.c), the host
 * benchmark (host_bench.c) and the C tests (test_agent.c, test_float_path.c).
 *
 *   fw_example1_config(c, i)   agent i (0-based) of Example 1 (n = 2)
 *   fw_example2_config(c, i)   agent i (0-based) of Example 2 (n = 3)
 * Both with the scenarios' robust design (docs/regularisation.md), with the
 * state resolution of this firmware's measurements (FW_STATE_RESOLUTION);
 * fw_capped_design() turns a configuration into the earlier capped design.
 *
 * Header-only (static functions) so that each program compiles it unchanged
 * with the firmware's -Werror flags. */
#ifndef FW_CONFIG_H
#define FW_CONFIG_H

#include <string.h>
#include "pyfc/fc.h"

#define FW_R(x) ((fc_real)(x))
#define FW_P(x) ((fc_plant_real)(x))

/* The loop: 3 agents, complete graph, agent 1 (index 0) pinned, y_r = 2. */
#define FW_N_AGENTS 3
#define FW_ORDER 2
#define FW_SLOTS 2
#define FW_DT FW_R(0.01)
#define FW_YR0 FW_R(2)
/* CAN codec: classic CAN, int16 with the protocol's default lsb 2^-12 (docs/can.md) */
#define FW_STATE_LSB FW_R(1.0 / 4096.0)
#define FW_REF_LSB FW_R(1.0 / 4096.0)
/* The rounding of the x_1 values the agent receives: float32 at |x| <= 2 (2^-23)
 * plus half the CAN lsb of the neighbours' states: the robust design smooths
 * its roots at the noise this leaves (fc_agent_config.state_resolution). */
#define FW_STATE_RESOLUTION FW_R(1.0 / 8388608.0 + 1.0 / 8192.0)
/* Example 1 plant */
#define FW_DIST_A FW_P(0.02)
#define FW_DIST_W FW_P(0.005)

/* initial plant states, in the plant's type: float in the firmware (built with
 * -DFC_PLANT_FLOAT, so fc_plant_real is fc_real there), double in the host tests */
static const fc_plant_real fw_x0[FW_N_AGENTS][FW_ORDER] = {
    {FW_P(0.6), FW_P(0.45)}, {FW_P(0.65), FW_P(0.6)}, {FW_P(0.75), FW_P(0.6)}};
/* neighbours of agent i (0-based), in slot order */
static const int fw_nb[FW_N_AGENTS][FW_SLOTS] = {{1, 2}, {0, 2}, {0, 1}};

/* The codec of the loop: the states x1, x2 and the reference y_r, y_r', y_r'' as int16. */
static inline fc_status fw_codec_init(fc_can_codec *c)
{
    fc_can_layout state, ref;
    memset(&state, 0, sizeof state);
    memset(&ref, 0, sizeof ref);
    state.encoding = ref.encoding = FC_CAN_INT16;
    state.n_values = FW_ORDER;
    ref.n_values = FW_ORDER + 1;
    for (int k = 0; k < FC_CAN_MAX_VALUES; k++) {
        state.lsb[k] = FW_STATE_LSB;
        ref.lsb[k] = FW_REF_LSB;
    }
    return fc_can_codec_init(c, &state, &ref);
}

/* The centres 2, 1, 0, -1, -2 on every input, sigma = 2. */
static inline fc_status fw_fls(fc_fuzzy *f, int n_inputs)
{
    fc_real centres[5 * 4], sigmas[5 * 4];
    for (int w = 0; w < 5; w++)
        for (int k = 0; k < n_inputs; k++) {
            centres[w * n_inputs + k] = FW_R(2 - w);
            sigmas[w * n_inputs + k] = FW_R(2);
        }
    return fc_fuzzy_init(f, n_inputs, 5, centres, sigmas);
}

/* What both examples share (pyfc/scenarios/example{1,2}.toml): order n, 2
 * slots, powers 3, chi 0.01, eta 1, eps_bar 0.01, kappa 0.01, delta 0.1, the
 * exact root with the robust design (phi_max 3, the roots smoothed at
 * FW_STATE_RESOLUTION's noise and their derivatives at 1e-5, lambda below the
 * sampled-loop gain bound 0.5, |theta| <= 10), the relay hysteresis quantizer
 * with rho = 0.9/1.1 (u_min per example), the basis above at step n with
 * theta0 = 0.2. */
static inline fc_status fw_common_config(fc_agent_config *c, int n, fc_real u_min)
{
    memset(c, 0, sizeof *c);
    c->order = n;
    c->n_slots = 2;
    for (int l = 0; l < n - 1; l++)
        c->power[l] = 3;
    for (int q = 0; q < n; q++) {
        c->chi[q] = FW_R(0.01);
        c->eta[q] = FW_R(1);
        c->eps_bar[q] = FW_R(0.01);
    }
    c->kappa = FW_R(0.01);
    c->delta = FW_R(0.1);
    c->root_mode = FC_ROOT_EXACT;
    c->root_eps = FW_R(1e-3);
    c->phi_max = FW_R(3);
    c->state_resolution = FW_STATE_RESOLUTION;
    c->root_slope_eps = FW_R(1e-5);
    c->gain_bound = FW_R(0.5);
    c->theta_max = FW_R(10);
    c->has_fls[n - 1] = 1;
    for (int w = 0; w < 5; w++)
        c->theta0[n - 1][w] = FW_R(0.2);
    c->quantizer.kind = FC_QUANT_HYSTERESIS;
    c->quantizer.reading = FC_HYST_RELAY;
    c->quantizer.u_min = u_min;
    c->quantizer.rho = FW_R(0.9) / FW_R(1.1);
    c->quantizer.n_levels = FC_QUANT_MAX_LEVELS;
    return fw_fls(&c->fls[n - 1], n);
}

/* The earlier capped design: the exact root and phi_max = 10, nothing else. */
static inline void fw_capped_design(fc_agent_config *c)
{
    c->phi_max = FW_R(10);
    c->state_resolution = c->root_slope_eps = c->gain_bound = c->theta_max = FW_R(0);
}

/* Example 1, agent i (0-based). */
static inline fc_status fw_example1_config(fc_agent_config *c, int i)
{
    static const fc_real cc[FW_N_AGENTS][2] = {
        {FW_R(0.15), FW_R(0.05)}, {FW_R(0.35), FW_R(0.01)}, {FW_R(0.35), FW_R(0.01)}};
    static const fc_real mm[FW_N_AGENTS] = {FW_R(0.5), FW_R(0.25), FW_R(0.25)};
    static const fc_real pp[FW_N_AGENTS] = {FW_R(0.1), FW_R(0.08), FW_R(0.08)};
    static const fc_real lam0[FW_N_AGENTS][2] = {
        {FW_R(0), FW_R(0.2)}, {FW_R(0), FW_R(0.2)}, {FW_R(0.2), FW_R(0.2)}};
    const fc_status st = fw_common_config(c, 2, FW_R(0.01));
    for (int q = 0; q < 2; q++) {
        c->c[q] = cc[i][q];
        c->gamma[q] = c->gamma_nb[q] = q == 1 ? FW_R(3) : FW_R(1);
        c->lambda0[q] = lam0[i][q];
    }
    c->m = mm[i];
    c->p = pp[i];
    return st;
}

/* Example 2 (n = 3): agent 1 pinned, y_r = 0.7, complete graph. */
#define FW_EX2_YR0 FW_R(0.7)
static const fc_plant_real fw_ex2_x0[FW_N_AGENTS][3] = {
    {FW_P(0.6), FW_P(0.2), FW_P(0.1)}, {FW_P(0.55), FW_P(0.2), FW_P(0.2)}, {FW_P(0.4), FW_P(0.2), FW_P(0.1)}};

/* Example 2, agent i (0-based). */
static inline fc_status fw_example2_config(fc_agent_config *c, int i)
{
    static const fc_real cc[FW_N_AGENTS][3] = {{FW_R(0.045), FW_R(0.04), FW_R(0.03)},
                                              {FW_R(0.04), FW_R(0.04), FW_R(0.02)},
                                              {FW_R(0.005), FW_R(0.005), FW_R(0.005)}};
    static const fc_real mm[FW_N_AGENTS] = {FW_R(0.4), FW_R(0.2), FW_R(0.1)};
    static const fc_real pp[FW_N_AGENTS] = {FW_R(0.1), FW_R(0.08), FW_R(0.08)};
    static const fc_real lam0[FW_N_AGENTS][3] = {
        {FW_R(0), FW_R(0.2), FW_R(0.2)}, {FW_R(0), FW_R(0.2), FW_R(0.2)}, {FW_R(0.2), FW_R(0.2), FW_R(0.2)}};
    const fc_status st = fw_common_config(c, 3, FW_R(0.02));
    for (int q = 0; q < 3; q++) {
        c->c[q] = cc[i][q];
        c->gamma[q] = c->gamma_nb[q] = q == 2 ? FW_R(0.1) : FW_R(1);
        c->lambda0[q] = lam0[i][q];
    }
    c->m = mm[i];
    c->p = pp[i];
    return st;
}

#if FC_MAX_ORDER >= 4
/* order4-ring (pyfc/scenarios/order4-ring.toml), agent 1 (index 0): n = 4, 3 slots
 * (agents 2, 4, 6), powers 1, the basis above at step 4 only (theta0 = 0), kappa 0.1,
 * stage 1 with c 4, eta 0.05, chi 2, the exact root and the robust design (exact
 * states: no state resolution). Needs the
 * default capacities (FC_MAX_ORDER 4). */
#define FW_RING_SLOTS 3
static const fc_real fw_ring_x0[4][4] = {{FW_R(0.3), FW_R(0), FW_R(0), FW_R(0)},
                                         {FW_R(0.2), FW_R(0.1), FW_R(0), FW_R(0)},
                                         {FW_R(-0.3), FW_R(0), FW_R(0), FW_R(0.1)},
                                         {FW_R(0.4), FW_R(0), FW_R(-0.1), FW_R(0)}};
/* y_r = 0.5 sin(0.05 t) and its first four derivatives at t = 0 */
static const fc_real fw_ring_yr[5] = {FW_R(0), FW_R(0.025), FW_R(0), FW_R(-6.25e-5), FW_R(0)};

static inline fc_status fw_order4_ring_config(fc_agent_config *c)
{
    static const fc_real cc[4] = {FW_R(4), FW_R(0.5), FW_R(0.5), FW_R(0.5)};
    const fc_status st = fw_common_config(c, 4, FW_R(0.01));
    c->eta[0] = FW_R(0.05);
    c->chi[0] = FW_R(2);
    c->state_resolution = FW_R(0); /* exact states */
    c->n_slots = FW_RING_SLOTS;
    for (int q = 0; q < 4; q++) {
        c->c[q] = cc[q];
        c->gamma[q] = c->gamma_nb[q] = FW_R(1);
        c->theta0[3][q] = FW_R(0);
    }
    c->theta0[3][4] = FW_R(0);
    for (int l = 0; l < 3; l++)
        c->power[l] = 1;
    c->kappa = FW_R(0.1);
    c->m = FW_R(0.5);
    c->p = FW_R(0.1);
    return st;
}
#endif

#endif /* FW_CONFIG_H */
