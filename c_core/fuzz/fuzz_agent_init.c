/* fuzz_agent_init.c - fc_agent_init on arbitrary configurations: a shipped one with
 * any of its fields (the fuzzy bases' raw arrays included) overwritten.
 *
 * Properties: an error leaves the instance byte-identical; an accepted configuration
 * evaluates and steps without a crash, and FC_OK implies that every output and
 * every estimate is finite; an error of eval or step leaves the agent byte-identical. */
#include "fuzz_agent_common.h"

static void mutate(fz_reader *r, fc_agent_config *c)
{
    const int k = fz_u8(r) % FC_MAX_ORDER, m = fz_u8(r) % FC_MAX_RULES, i = fz_u8(r) % FC_MAX_FLS_INPUTS;
    switch (fz_u8(r) % 32) {
    case 0: c->order = fz_int(r, 1, FC_MAX_ORDER); break;
    case 1: c->n_slots = fz_int(r, 0, FC_MAX_NEIGHBOURS); break;
    case 2: c->power[k] = fz_int(r, 1, FC_MAX_POWER); break;
    case 3: c->c[k] = fz_real(r, 0, 20); break;
    case 4: c->m = fz_real(r, 0, 20); break;
    case 5: c->p = fz_real(r, 0, 2); break;
    case 6: c->gamma[k] = fz_real(r, 0, 10); break;
    case 7: c->gamma_nb[k] = fz_real(r, 0, 10); break;
    case 8: c->chi[k] = fz_real(r, 0, 10); break;
    case 9: c->eta[k] = fz_real(r, 0, 2); break;
    case 10: c->eps_bar[k] = fz_real(r, 0, 2); break;
    case 11: c->kappa = fz_real(r, 0, 2); break;
    case 12: c->delta = fz_real(r, 0, 1); break;
    case 13: c->root_mode = fz_int(r, 0, 1); break;
    case 14: c->root_eps = fz_real(r, 0, 1); break;
    case 15: c->phi_max = fz_real(r, 0, 20); break;
    case 16: c->state_resolution = fz_real(r, 0, 0.1); break;
    case 17: c->root_slope_eps = fz_real(r, 0, 0.1); break;
    case 18: c->gain_bound = fz_real(r, 0, 2); break;
    case 19: c->theta_max = fz_real(r, 0, 20); break;
    case 20: c->has_fls[k] = fz_int(r, 0, 1); break;
    case 21: c->fls[k].n_inputs = fz_int(r, 1, FC_MAX_FLS_INPUTS); break;
    case 22: c->fls[k].n_rules = fz_int(r, 1, FC_MAX_RULES); break;
    case 23: c->fls[k].centre[m][i] = fz_real(r, -5, 5); break;
    case 24: c->fls[k].half_inv_var[m][i] = fz_real(r, 0, 10); break;
    case 25: c->theta0[k][m] = fz_real(r, -20, 20); break;
    case 26: c->lambda0[k] = fz_real(r, -1, 5); break;
    case 27: c->quantizer.kind = fz_int(r, 0, 2); break;
    case 28: c->quantizer.u_min = fz_real(r, 0, 1); break;
    case 29: c->quantizer.rho = fz_real(r, 0, 1); break;
    case 30: c->quantizer.n_levels = fz_int(r, 1, FC_QUANT_MAX_LEVELS); break;
    default: c->kernel = fz_int(r, 0, 2); c->quantizer.reading = fz_int(r, 0, 1); break;
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    fz_reader r = {data, size};
    fc_agent_config c;
    fz_base_config(&r, &c);
    const int n_mut = fz_u8(&r) % 8;
    for (int j = 0; j < n_mut; j++)
        mutate(&r, &c);
    static fc_agent a, before;
    memset(&a, 0xC3, sizeof a);
    before = a;
    const fc_status st = fc_agent_init(&a, &c);
    if (st != FC_OK) {
        FZ_CHECK(memcmp(&a, &before, sizeof a) == 0, "init wrote the instance on error (%s)", fc_status_name(st));
        return 0;
    }
    FZ_CHECK(fz_estimates_finite(&a), "init left a non-finite estimate");
    fz_inputs in;
    fz_draw_inputs(&r, &in, 2);
    const size_t need = fc_agent_workspace_size(&a);
    FZ_CHECK(need <= FZ_WORK_LEN, "workspace %zu", need);
    if (need > ((size_t)1 << 16)) /* a large jets configuration: init is what this target is for */
        return 0;
    for (int step = 0; step < 2; step++)
        if (fz_eval_then_step(&a, &in, fz_work, need) != FC_OK)
            break;
    return 0;
}
