/* fuzz_agent_step.c - fc_agent_eval, fc_agent_step and fc_network_step of the shipped
 * configurations (either kernel) on arbitrary inputs, with an arbitrary, short or
 * NULL workspace.
 *
 * Properties: eval never changes the agent; an error of step leaves the agent
 * byte-identical; FC_OK implies every output and every estimate finite; a network
 * error leaves the failing agent and every later one byte-identical (every agent
 * when the network itself is refused). */
#include "fuzz_agent_common.h"

#define FZ_NET 3

static fc_real *draw_work(fz_reader *r, size_t need, size_t *len)
{
    switch (fz_u8(r) % 4) {
    case 0: *len = fz_u8(r); return NULL;
    case 1: *len = need > 0 ? need - 1 - (size_t)(fz_u32(r) % need) : 0; return fz_work;
    default: *len = need; return fz_work;
    }
}

static void one_agent(fz_reader *r)
{
    fc_agent_config c;
    fz_base_config(r, &c);
    /* the jets kernel now and then (the closed one is what ships): at n = 4 it costs ~150x */
    c.kernel = (fz_u8(r) & 15) == 0 && c.order < 4 ? FC_KERNEL_JETS : FC_KERNEL_AUTO;
    static fc_agent a;
    FZ_CHECK(fc_agent_init(&a, &c) == FC_OK, "init of a shipped configuration");
    const double scale = (fz_u8(r) & 1) ? 2.0 : 1e3;
    for (int step = 0; step < 4 && r->n > 0; step++) {
        fz_inputs in;
        fz_draw_inputs(r, &in, scale);
        size_t len;
        fc_real *w = draw_work(r, fc_agent_workspace_size(&a), &len);
        (void)fz_eval_then_step(&a, &in, w, len);
    }
}

static void network(fz_reader *r)
{
    static fc_agent ag[FZ_NET], before[FZ_NET];
    const int ex2 = fz_u8(r) & 1;
    for (int i = 0; i < FZ_NET; i++) {
        fc_agent_config c;
        FZ_CHECK((ex2 ? fw_example2_config(&c, i) : fw_example1_config(&c, i)) == FC_OK, "config");
        c.kernel = (fz_u8(r) & 15) == 0 ? FC_KERNEL_JETS : FC_KERNEL_AUTO;
        FZ_CHECK(fc_agent_init(&ag[i], &c) == FC_OK, "init");
    }
    const int n = ag[0].cfg.order, max_slots = fz_int(r, 0, FC_MAX_NEIGHBOURS);
    for (int step = 0; step < 4 && r->n > 0; step++) {
        int nb_index[FZ_NET * FC_MAX_NEIGHBOURS];
        fc_real nb_weight[FZ_NET * FC_MAX_NEIGHBOURS], x[FZ_NET * FC_MAX_ORDER], mu[FZ_NET], yr[FC_MAX_ORDER + 1];
        for (int k = 0; k < FZ_NET * FC_MAX_NEIGHBOURS; k++) {
            nb_index[k] = (fz_u8(r) & 15) == 0 ? fz_int(r, -2, 5) : fw_nb[(k / (max_slots > 0 ? max_slots : 1)) % FZ_NET][k % 2];
            nb_weight[k] = fz_real(r, 0, 2);
        }
        for (int k = 0; k < FZ_NET * n; k++)
            x[k] = fz_real(r, -2, 2);
        for (int i = 0; i < FZ_NET; i++)
            mu[i] = fz_real(r, 0, 2);
        for (int k = 0; k <= n; k++)
            yr[k] = fz_real(r, -2, 2);
        const fc_real dt = fz_real(r, 1e-4, 0.05);
        size_t len;
        fc_real *w = draw_work(r, fc_agent_workspace_size(&ag[0]), &len);
        fc_real u[FZ_NET], qu[FZ_NET];
        memcpy(before, ag, sizeof ag);
        int failed = -7;
        const fc_status st = fc_network_step(ag, FZ_NET, max_slots, x, nb_index, nb_weight, mu, yr, dt, w, len, u, qu,
                                             &failed);
        if (st == FC_OK) {
            FZ_CHECK(failed == -1, "failed %d on FC_OK", failed);
            for (int i = 0; i < FZ_NET; i++)
                FZ_CHECK(fz_estimates_finite(&ag[i]) && fz_finite(u[i]) && fz_finite(qu[i]), "agent %d", i);
            continue;
        }
        const int from = failed < 0 ? 0 : failed;
        FZ_CHECK(failed >= -1 && failed < FZ_NET, "failed %d", failed);
        for (int i = from; i < FZ_NET; i++)
            FZ_CHECK(memcmp(&ag[i], &before[i], sizeof ag[i]) == 0, "agent %d changed by a failed network step (%s)", i,
                     fc_status_name(st));
        if (failed >= 0) /* the agents before it stepped: a later retry must start from here */
            for (int i = 0; i < failed; i++)
                FZ_CHECK(fz_estimates_finite(&ag[i]), "agent %d", i);
        return;
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    fz_reader r = {data, size};
    if (fz_u8(&r) & 1)
        network(&r);
    else
        one_agent(&r);
    return 0;
}
