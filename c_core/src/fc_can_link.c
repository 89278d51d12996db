/* fc_can_link.c - the receive side's rules (fc_can_link.h). */
#include "pyfc/fc_can_link.h"
#include "fc_math.h"

#define STALE_WINDOW 255 /* an 8-bit counter cannot tell ticks further back */

fc_status fc_can_link_init(fc_can_link *lt, const fc_can_link_config *cfg, const fc_can_codec *codec)
{
    if (!lt || !cfg || !codec)
        return FC_E_NULL;
    if (cfg->kind != FC_CAN_KIND_STATE && cfg->kind != FC_CAN_KIND_REFERENCE)
        return FC_E_CAN_LINK_KIND;
    if (cfg->kind == FC_CAN_KIND_REFERENCE ? cfg->n_slots != 1
                                           : (cfg->n_slots < 0 || cfg->n_slots > FC_CAN_LINK_MAX_SLOTS))
        return FC_E_CAN_LINK_SLOTS;
    if (cfg->kind == FC_CAN_KIND_STATE) {
        if (cfg->own < 1 || cfg->own > FC_CAN_MAX_AGENT || cfg->n_agents < 1 || cfg->n_agents > FC_CAN_MAX_AGENT)
            return FC_E_CAN_LINK_AGENT;
        for (int b = 0; b < cfg->n_slots; b++) {
            if (cfg->agent[b] < 1 || cfg->agent[b] > cfg->n_agents || cfg->agent[b] == cfg->own)
                return FC_E_CAN_LINK_AGENT;
            for (int c = 0; c < b; c++)
                if (cfg->agent[c] == cfg->agent[b])
                    return FC_E_CAN_LINK_AGENT;
            if (!FC_IS_FINITE(cfg->weight[b]) || cfg->weight[b] < FC_R(0))
                return FC_E_AGENT_WEIGHT;
        }
    }
    if (cfg->timeout < 0)
        return FC_E_CAN_LINK_TIMEOUT;
    lt->cfg = *cfg;
    lt->group = cfg->kind == FC_CAN_KIND_STATE ? codec->state : codec->reference;
    fc_can_link_reset(lt);
    return FC_OK;
}

void fc_can_link_reset(fc_can_link *lt)
{
    if (!lt)
        return;
    for (int b = 0; b < FC_CAN_LINK_MAX_SLOTS; b++) {
        for (int k = 0; k < FC_CAN_MAX_VALUES; k++)
            lt->value[b][k] = FC_R(0);
        lt->tick[b] = FC_CAN_LINK_NEVER;
        lt->lost[b] = 0; /* expected until the timeout says otherwise */
        lt->counted_lost[b] = 0;
        for (int p = 0; p < FC_CAN_LINK_PENDING; p++) {
            lt->pending[b][p].tick = FC_CAN_LINK_NEVER;
            lt->pending[b][p].parts = 0;
        }
    }
    const fc_can_link_stats zero = {0, 0, 0, 0, 0, 0, 0, 0, 0};
    lt->stats = zero;
}

static int slot_of(const fc_can_link *lt, const fc_can_message *msg)
{
    if (lt->cfg.kind == FC_CAN_KIND_REFERENCE)
        return 0;
    for (int b = 0; b < lt->cfg.n_slots; b++)
        if (lt->cfg.agent[b] == msg->agent)
            return b;
    return -1;
}

/* The entry holding `tick`, else a free one, else the oldest (replaced). */
static fc_can_link_pending *entry_for(fc_can_link *lt, int b, long tick, int *found)
{
    fc_can_link_pending *free_entry = 0, *oldest = &lt->pending[b][0];
    for (int p = 0; p < FC_CAN_LINK_PENDING; p++) {
        fc_can_link_pending *e = &lt->pending[b][p];
        if (e->tick == tick && e->parts) {
            *found = 1;
            return e;
        }
        if (!e->parts && !free_entry)
            free_entry = e;
        if (e->parts && (!oldest->parts || e->tick < oldest->tick))
            oldest = e;
    }
    *found = 0;
    return free_entry ? free_entry : oldest;
}

fc_can_link_outcome fc_can_link_accept(fc_can_link *lt, const fc_can_message *msg, long now)
{
    if (!lt || !msg || msg->kind != lt->cfg.kind || msg->part < 0 || msg->part >= lt->group.parts ||
        msg->first != msg->part * lt->group.per_frame || msg->count < 1 ||
        msg->first + msg->count > lt->group.layout.n_values || now < 0 || now > FC_CAN_LINK_TICK_MAX)
        return FC_CAN_LINK_IGNORED;
    if (lt->cfg.kind == FC_CAN_KIND_STATE) {
        if (msg->agent == lt->cfg.own) {
            lt->stats.own++; /* UDP multicast loops our own frames back */
            return FC_CAN_LINK_OWN;
        }
        if (msg->agent < 1 || msg->agent > lt->cfg.n_agents) {
            lt->stats.foreign++;
            return FC_CAN_LINK_FOREIGN;
        }
    }
    const int b = slot_of(lt, msg);
    if (b < 0) {
        lt->stats.not_neighbour++;
        return FC_CAN_LINK_NOT_NEIGHBOUR;
    }
    if (msg->invalid) {
        lt->stats.out_of_range++;
        return FC_CAN_LINK_OUT_OF_RANGE;
    }
    long tick;
    (void)fc_can_counter_tick(msg->counter, now + 1, &tick); /* cannot fail: now + 1 >= 1 */
    if (tick <= lt->tick[b] || tick < now - STALE_WINDOW) {
        lt->stats.stale++;
        lt->stats.replayed++;
        return FC_CAN_LINK_STALE;
    }
    int found;
    fc_can_link_pending *e = entry_for(lt, b, tick, &found);
    const unsigned bit = 1u << msg->part;
    if (found && (e->parts & bit)) {
        lt->stats.stale++; /* a second copy of a part already held */
        return FC_CAN_LINK_STALE;
    }
    if (!found) {
        e->tick = tick;
        e->parts = 0;
    }
    for (int k = 0; k < msg->count; k++)
        e->value[msg->first + k] = msg->value[k];
    e->parts |= bit;
    lt->stats.accepted++;
    return FC_CAN_LINK_ACCEPTED;
}

fc_status fc_can_link_snapshot(fc_can_link *lt, long now, fc_real *x, fc_real *a, long *age)
{
    if (!lt)
        return FC_E_NULL;
    if (lt->cfg.kind != FC_CAN_KIND_STATE && lt->cfg.kind != FC_CAN_KIND_REFERENCE)
        return FC_E_NOT_INITIALISED;
    if (now < 0 || now > FC_CAN_LINK_TICK_MAX)
        return FC_E_CAN_TICK;
    const unsigned complete = (1u << lt->group.parts) - 1u;
    const int n = lt->group.layout.n_values;
    for (int b = 0; b < lt->cfg.n_slots; b++) {
        fc_can_link_pending *best = 0;
        for (int p = 0; p < FC_CAN_LINK_PENDING; p++) {
            fc_can_link_pending *e = &lt->pending[b][p];
            if (e->parts == complete && e->tick <= now && (!best || e->tick > best->tick))
                best = e;
        }
        if (best) {
            for (int k = 0; k < n; k++)
                lt->value[b][k] = best->value[k];
            lt->tick[b] = best->tick;
            for (int p = 0; p < FC_CAN_LINK_PENDING; p++) { /* every held tick up to it is done */
                fc_can_link_pending *e = &lt->pending[b][p];
                if (e->parts && e->tick <= lt->tick[b]) {
                    e->parts = 0;
                    e->tick = FC_CAN_LINK_NEVER;
                }
            }
        }
        const int lost = lt->cfg.timeout > 0 && now - lt->tick[b] > lt->cfg.timeout;
        if (lost && !lt->lost[b] && lt->tick[b] != FC_CAN_LINK_NEVER) {
            lt->stats.lost_events++;
            lt->counted_lost[b] = 1;
        }
        if (!lost && lt->counted_lost[b]) { /* a recovery follows a counted loss only */
            lt->stats.recoveries++;
            lt->counted_lost[b] = 0;
        }
        lt->lost[b] = (uint8_t)lost;
        if (x)
            for (int k = 0; k < n; k++)
                x[b * n + k] = lt->value[b][k];
        if (a)
            a[b] = lost ? FC_R(0) : lt->cfg.weight[b];
        if (age)
            age[b] = now - lt->tick[b];
    }
    return FC_OK;
}

int fc_can_link_has_fresh(const fc_can_link *lt, long now)
{
    if (!lt || (lt->cfg.kind != FC_CAN_KIND_STATE && lt->cfg.kind != FC_CAN_KIND_REFERENCE))
        return 0;
    const unsigned complete = (1u << lt->group.parts) - 1u;
    for (int b = 0; b < lt->cfg.n_slots; b++) {
        if (lt->lost[b] || lt->tick[b] >= now)
            continue;
        int held = 0;
        for (int p = 0; p < FC_CAN_LINK_PENDING; p++)
            if (lt->pending[b][p].parts == complete && lt->pending[b][p].tick == now)
                held = 1;
        if (!held)
            return 0;
    }
    return 1;
}
