/* test_can_link.c - the receive side's rules (fc_can_link): routing, stale and
 * duplicate parts, "not available" values, parts assembly, the timeout and
 * recovery, the lockstep check, the bounded pending store. */
#include <string.h>

#include "pyfc/fc.h"
#include "test_util.h"

#define R(x) ((fc_real)(x))

static fc_can_codec codec_of(int n_state)
{
    fc_can_layout s, r;
    memset(&s, 0, sizeof s);
    memset(&r, 0, sizeof r);
    s.encoding = r.encoding = FC_CAN_INT16;
    s.n_values = n_state;
    r.n_values = 3;
    for (int k = 0; k < FC_CAN_MAX_VALUES; k++)
        s.lsb[k] = r.lsb[k] = R(1) / R(4096);
    fc_can_codec c;
    (void)fc_can_codec_init(&c, &s, &r);
    return c;
}

/* agent 1 of a 4-agent network, neighbours 2 (a = 1) and 3 (a = 0.5) */
static fc_status link_of(fc_can_link *lt, const fc_can_codec *c, long timeout)
{
    fc_can_link_config cfg;
    memset(&cfg, 0, sizeof cfg);
    cfg.kind = FC_CAN_KIND_STATE;
    cfg.own = 1;
    cfg.n_agents = 4;
    cfg.n_slots = 2;
    cfg.agent[0] = 2, cfg.agent[1] = 3;
    cfg.weight[0] = R(1), cfg.weight[1] = R(0.5);
    cfg.timeout = timeout;
    return fc_can_link_init(lt, &cfg, c);
}

/* the message a frame of `agent`'s state x (of tick `tick`, part `part`) decodes to */
static fc_can_message state_msg(const fc_can_codec *c, int agent, int part, const fc_real *x, long tick)
{
    fc_can_frame f;
    fc_can_message m;
    memset(&m, 0, sizeof m);
    if (fc_can_pack_state(c, agent, part, x, (uint8_t)(tick & 0xFF), &f, NULL) != FC_OK ||
        fc_can_unpack(c, &f, &m) != FC_OK)
        m.kind = -1;
    return m;
}

static void test_init_refusals(void)
{
    const fc_can_codec c = codec_of(2);
    fc_can_link lt;
    fc_can_link_config cfg;
    memset(&cfg, 0, sizeof cfg);
    cfg.kind = FC_CAN_KIND_STATE, cfg.own = 1, cfg.n_agents = 3, cfg.n_slots = 2, cfg.timeout = 10;
    cfg.agent[0] = 2, cfg.agent[1] = 3, cfg.weight[0] = cfg.weight[1] = R(1);
    CHECK(fc_can_link_init(&lt, &cfg, &c) == FC_OK);
    fc_can_link_config one = cfg; /* the smallest network: one agent, no neighbours */
    one.n_agents = 1, one.n_slots = 0;
    CHECK(fc_can_link_init(&lt, &one, &c) == FC_OK);
    fc_can_link_config bad = cfg;
    bad.kind = FC_CAN_KIND_SYNC;
    CHECK(fc_can_link_init(&lt, &bad, &c) == FC_E_CAN_LINK_KIND);
    bad = cfg, bad.n_slots = FC_CAN_LINK_MAX_SLOTS + 1;
    CHECK(fc_can_link_init(&lt, &bad, &c) == FC_E_CAN_LINK_SLOTS);
    bad = cfg, bad.agent[1] = 2;
    CHECK(fc_can_link_init(&lt, &bad, &c) == FC_E_CAN_LINK_AGENT);
    bad = cfg, bad.agent[1] = 1;
    CHECK(fc_can_link_init(&lt, &bad, &c) == FC_E_CAN_LINK_AGENT);
    bad = cfg, bad.agent[1] = 4;
    CHECK(fc_can_link_init(&lt, &bad, &c) == FC_E_CAN_LINK_AGENT);
    bad = cfg, bad.own = 0;
    CHECK(fc_can_link_init(&lt, &bad, &c) == FC_E_CAN_LINK_AGENT);
    bad = cfg, bad.weight[0] = R(-1);
    CHECK(fc_can_link_init(&lt, &bad, &c) == FC_E_AGENT_WEIGHT);
    bad = cfg, bad.timeout = -1;
    CHECK(fc_can_link_init(&lt, &bad, &c) == FC_E_CAN_LINK_TIMEOUT);
    bad = cfg, bad.kind = FC_CAN_KIND_REFERENCE; /* the reference has exactly one slot */
    CHECK(fc_can_link_init(&lt, &bad, &c) == FC_E_CAN_LINK_SLOTS);
    bad.n_slots = 1;
    CHECK(fc_can_link_init(&lt, &bad, &c) == FC_OK);
    CHECK(fc_can_link_init(NULL, &cfg, &c) == FC_E_NULL);
}

static void test_routing_stale_duplicates_and_not_available(void)
{
    const fc_can_codec c = codec_of(2);
    fc_can_link lt;
    CHECK(link_of(&lt, &c, 10) == FC_OK);
    const fc_real x2[2] = {R(0.5), R(-0.5)}, x3[2] = {R(1), R(1)}, wild[2] = {R(7), R(7)}, out[2] = {R(9), R(1)};
    fc_can_message m = state_msg(&c, 2, 0, x2, 5);
    CHECK(fc_can_link_accept(&lt, &m, 5) == FC_CAN_LINK_ACCEPTED);
    m = state_msg(&c, 3, 0, x3, 5);
    CHECK(fc_can_link_accept(&lt, &m, 5) == FC_CAN_LINK_ACCEPTED);
    m = state_msg(&c, 1, 0, wild, 5);
    CHECK(fc_can_link_accept(&lt, &m, 5) == FC_CAN_LINK_OWN);
    m = state_msg(&c, 4, 0, wild, 5);
    CHECK(fc_can_link_accept(&lt, &m, 5) == FC_CAN_LINK_NOT_NEIGHBOUR);
    m = state_msg(&c, 50, 0, wild, 5);
    CHECK(fc_can_link_accept(&lt, &m, 5) == FC_CAN_LINK_FOREIGN);
    m = state_msg(&c, 2, 0, wild, 5); /* same tick, other values: the first copy wins */
    CHECK(fc_can_link_accept(&lt, &m, 5) == FC_CAN_LINK_STALE);
    m = state_msg(&c, 2, 0, out, 6); /* 9 is beyond +-8: sent as "not available" */
    CHECK(m.invalid == 1u && fc_can_link_accept(&lt, &m, 6) == FC_CAN_LINK_OUT_OF_RANGE);
    fc_real x[4], a[2];
    long age[2];
    CHECK(fc_can_link_snapshot(&lt, 5, x, a, age) == FC_OK);
    CHECK(x[0] == R(0.5) && x[1] == R(-0.5) && x[2] == R(1) && x[3] == R(1));
    CHECK(a[0] == R(1) && a[1] == R(0.5) && age[0] == 0 && age[1] == 0);
    m = state_msg(&c, 2, 0, wild, 3); /* older than the state taken: a replay */
    CHECK(fc_can_link_accept(&lt, &m, 6) == FC_CAN_LINK_STALE);
    CHECK(fc_can_link_snapshot(&lt, 6, x, a, age) == FC_OK);
    CHECK(x[0] == R(0.5) && age[0] == 1 && a[0] == R(1)); /* the out-of-range state of tick 6 never counts */
    CHECK(lt.stats.accepted == 2 && lt.stats.stale == 2 && lt.stats.out_of_range == 1 && lt.stats.own == 1 &&
          lt.stats.foreign == 1 && lt.stats.not_neighbour == 1 && lt.stats.lost_events == 0);
    CHECK(lt.stats.replayed == 1); /* the replay of tick 3, not the second copy held at tick 5 */
    /* a message of another kind is not this table's */
    fc_can_frame f;
    fc_can_message sync;
    CHECK(fc_can_pack_sync(3, &f) == FC_OK && fc_can_unpack(&c, &f, &sync) == FC_OK);
    CHECK(fc_can_link_accept(&lt, &sync, 6) == FC_CAN_LINK_IGNORED);
}

static void test_timeout_loss_and_recovery(void)
{
    const fc_can_codec c = codec_of(2);
    fc_can_link lt;
    CHECK(link_of(&lt, &c, 10) == FC_OK);
    fc_real x[4], a[2];
    long age[2];
    /* never heard: weight 0, not counted as a loss */
    CHECK(fc_can_link_snapshot(&lt, 0, x, a, age) == FC_OK && a[0] == R(0) && a[1] == R(0));
    CHECK(lt.stats.lost_events == 0 && x[0] == R(0));
    const fc_real x2[2] = {R(0.25), R(0.25)};
    for (long k = 1; k <= 30; k++) {
        if (k <= 5 || k >= 25) { /* agent 2 silent over 6..24 */
            fc_can_message m = state_msg(&c, 2, 0, x2, k);
            CHECK(fc_can_link_accept(&lt, &m, k) == FC_CAN_LINK_ACCEPTED);
        }
        CHECK(fc_can_link_snapshot(&lt, k, x, a, age) == FC_OK);
        const int lost = k > 15 && k < 25;
        CHECKF(a[0] == (lost ? R(0) : R(1)), "tick %ld", k);
        if (k >= 6 && k < 25)
            CHECKF(age[0] == k - 5 && x[0] == R(0.25), "tick %ld: last valid state, aged", k);
    }
    CHECK(lt.stats.lost_events == 1 && lt.stats.recoveries == 1);
    /* agent 3, never heard, is neither lost nor recovered in the counts */
    CHECK(a[1] == R(0));
}

static void test_two_part_states_and_lockstep(void)
{
    const fc_can_codec c = codec_of(4); /* two frames per state */
    fc_can_link lt;
    CHECK(link_of(&lt, &c, 10) == FC_OK);
    const fc_real x2[4] = {R(1), R(2), R(3), R(4)}, x3[4] = {R(-1), R(-2), R(-3), R(-4)};
    CHECK(fc_can_link_has_fresh(&lt, 0) == 0);
    fc_can_message m = state_msg(&c, 2, 0, x2, 0);
    CHECK(fc_can_link_accept(&lt, &m, 0) == FC_CAN_LINK_ACCEPTED);
    m = state_msg(&c, 3, 1, x3, 0);
    CHECK(fc_can_link_accept(&lt, &m, 0) == FC_CAN_LINK_ACCEPTED);
    CHECK(fc_can_link_has_fresh(&lt, 0) == 0); /* each has one part of two */
    m = state_msg(&c, 2, 1, x2, 0);
    CHECK(fc_can_link_accept(&lt, &m, 0) == FC_CAN_LINK_ACCEPTED);
    m = state_msg(&c, 3, 0, x3, 0);
    CHECK(fc_can_link_accept(&lt, &m, 0) == FC_CAN_LINK_ACCEPTED);
    CHECK(fc_can_link_has_fresh(&lt, 0) == 1);
    fc_real x[8], a[2];
    long age[2];
    CHECK(fc_can_link_snapshot(&lt, 0, x, a, age) == FC_OK);
    for (int k = 0; k < 4; k++)
        CHECK(x[k] == x2[k] && x[4 + k] == x3[k]);
    /* tick 1: agent 2's part 1 lost; a neighbour one tick ahead (tick 2) is held, not used yet */
    m = state_msg(&c, 2, 0, x3, 1);
    CHECK(fc_can_link_accept(&lt, &m, 1) == FC_CAN_LINK_ACCEPTED);
    m = state_msg(&c, 3, 0, x2, 2);
    CHECK(fc_can_link_accept(&lt, &m, 1) == FC_CAN_LINK_ACCEPTED);
    m = state_msg(&c, 3, 1, x2, 2);
    CHECK(fc_can_link_accept(&lt, &m, 1) == FC_CAN_LINK_ACCEPTED);
    CHECK(fc_can_link_snapshot(&lt, 1, x, a, age) == FC_OK);
    CHECK(x[0] == x2[0] && age[0] == 1 && x[4] == x3[0] && age[1] == 1);
    CHECK(fc_can_link_snapshot(&lt, 2, x, a, age) == FC_OK);
    CHECK(x[4] == x2[0] && age[1] == 0 && age[0] == 2); /* agent 2's tick 1 never completed */
    /* the incomplete tick 1 of agent 2 is forgotten once a newer state is taken */
    m = state_msg(&c, 2, 0, x2, 3);
    CHECK(fc_can_link_accept(&lt, &m, 3) == FC_CAN_LINK_ACCEPTED);
    m = state_msg(&c, 2, 1, x2, 3);
    CHECK(fc_can_link_accept(&lt, &m, 3) == FC_CAN_LINK_ACCEPTED);
    CHECK(fc_can_link_snapshot(&lt, 3, x, a, age) == FC_OK && age[0] == 0);
    int held = 0;
    for (int p = 0; p < FC_CAN_LINK_PENDING; p++)
        held += lt.pending[0][p].parts != 0;
    CHECK(held == 0);
}

static void test_bounded_pending_replaces_the_oldest(void)
{
    const fc_can_codec c = codec_of(4);
    fc_can_link lt;
    CHECK(link_of(&lt, &c, 0) == FC_OK); /* timeout 0: never lost */
    const fc_real x2[4] = {R(1), R(2), R(3), R(4)};
    /* part 0 of ticks 0..PENDING (one more than held), never part 1 */
    for (long k = 0; k <= FC_CAN_LINK_PENDING; k++) {
        fc_can_message m = state_msg(&c, 2, 0, x2, k);
        CHECK(fc_can_link_accept(&lt, &m, k) == FC_CAN_LINK_ACCEPTED);
    }
    /* tick 0 was replaced: its part 1 now starts a new entry (and replaces tick 1) but never completes */
    fc_can_message m = state_msg(&c, 2, 1, x2, 0);
    CHECK(fc_can_link_accept(&lt, &m, FC_CAN_LINK_PENDING) == FC_CAN_LINK_ACCEPTED);
    m = state_msg(&c, 2, 1, x2, FC_CAN_LINK_PENDING);
    CHECK(fc_can_link_accept(&lt, &m, FC_CAN_LINK_PENDING) == FC_CAN_LINK_ACCEPTED);
    fc_real x[8], a[2];
    long age[2];
    CHECK(fc_can_link_snapshot(&lt, FC_CAN_LINK_PENDING, x, a, age) == FC_OK);
    CHECK(age[0] == 0 && x[3] == R(4) && a[0] == R(1));
    CHECK(fc_can_link_snapshot(&lt, 1000, x, a, age) == FC_OK && a[0] == R(1) && age[0] == 1000 - FC_CAN_LINK_PENDING);
}

static void test_reference_table(void)
{
    const fc_can_codec c = codec_of(2);
    fc_can_link lt;
    fc_can_link_config cfg;
    memset(&cfg, 0, sizeof cfg);
    cfg.kind = FC_CAN_KIND_REFERENCE, cfg.n_slots = 1, cfg.timeout = 0;
    CHECK(fc_can_link_init(&lt, &cfg, &c) == FC_OK);
    const fc_real yr[3] = {R(2), R(0.5), R(-0.25)};
    fc_can_frame f;
    fc_can_message m;
    fc_real v[3];
    CHECK(fc_can_link_snapshot(&lt, 0, v, NULL, NULL) == FC_OK && v[0] == R(0)); /* zeros before any */
    CHECK(fc_can_link_has_fresh(&lt, 0) == 0);
    CHECK(fc_can_pack_reference(&c, 0, yr, 0, &f, NULL) == FC_OK && fc_can_unpack(&c, &f, &m) == FC_OK);
    CHECK(fc_can_link_accept(&lt, &m, 0) == FC_CAN_LINK_ACCEPTED && fc_can_link_has_fresh(&lt, 0) == 1);
    CHECK(fc_can_link_accept(&lt, &m, 0) == FC_CAN_LINK_STALE);
    CHECK(fc_can_link_snapshot(&lt, 0, v, NULL, NULL) == FC_OK && v[0] == R(2) && v[1] == R(0.5) && v[2] == R(-0.25));
    CHECK(fc_can_link_snapshot(&lt, 5000, v, NULL, NULL) == FC_OK && v[0] == R(2) && !lt.lost[0]);
    const fc_real x[2] = {R(1), R(1)};
    fc_can_message s = state_msg(&c, 2, 0, x, 1);
    CHECK(fc_can_link_accept(&lt, &s, 1) == FC_CAN_LINK_IGNORED);
    CHECK(lt.stats.accepted == 1 && lt.stats.stale == 1 && lt.stats.lost_events == 0);
    fc_can_link_reset(&lt);
    CHECK(lt.stats.accepted == 0 && lt.tick[0] == FC_CAN_LINK_NEVER);
}

/* The edges the mutation run found untested (docs/mutation.md): an exact repeat of
 * the tick already taken, the shortest timeout, and the largest tick. */
static void test_edges(void)
{
    const fc_can_codec c = codec_of(2);
    fc_can_link lt;
    fc_real x[4], a[2];
    long age[2];
    const fc_real x2[2] = {R(0.25), R(-0.5)};
    /* a frame of tick 5, taken at 5, arriving again at 5: stale, not a new state */
    CHECK(link_of(&lt, &c, 10) == FC_OK);
    fc_can_message m = state_msg(&c, 2, 0, x2, 5);
    CHECK(fc_can_link_accept(&lt, &m, 5) == FC_CAN_LINK_ACCEPTED);
    CHECK(fc_can_link_snapshot(&lt, 5, x, a, age) == FC_OK && age[0] == 0);
    const long stale = lt.stats.stale;
    const long replayed = lt.stats.replayed;
    CHECK(fc_can_link_accept(&lt, &m, 5) == FC_CAN_LINK_STALE && lt.stats.stale == stale + 1);
    CHECK(fc_can_link_accept(&lt, &m, 6) == FC_CAN_LINK_STALE && lt.stats.stale == stale + 2);
    CHECK(lt.stats.replayed == replayed + 2); /* its tick was already taken */
    /* timeout = 1: one tick without a new state is still alive, two are lost */
    CHECK(link_of(&lt, &c, 1) == FC_OK);
    m = state_msg(&c, 2, 0, x2, 5);
    CHECK(fc_can_link_accept(&lt, &m, 5) == FC_CAN_LINK_ACCEPTED);
    CHECK(fc_can_link_snapshot(&lt, 5, x, a, age) == FC_OK && a[0] == R(1));
    CHECK(fc_can_link_snapshot(&lt, 6, x, a, age) == FC_OK && a[0] == R(1) && age[0] == 1);
    CHECK(fc_can_link_snapshot(&lt, 7, x, a, age) == FC_OK && a[0] == R(0) && lt.stats.lost_events == 1);
    /* the largest tick is still a tick: its ages fit in a long (a slot never heard
     * is FC_CAN_LINK_TICK_MAX - FC_CAN_LINK_NEVER = LONG_MAX - 1 old) */
    CHECK(link_of(&lt, &c, 10) == FC_OK);
    CHECK(fc_can_link_snapshot(&lt, FC_CAN_LINK_TICK_MAX, x, a, age) == FC_OK);
    CHECK(age[1] == LONG_MAX - 1 && a[1] == R(0));
    CHECK(fc_can_link_snapshot(&lt, FC_CAN_LINK_TICK_MAX + 1L, x, a, age) == FC_E_CAN_TICK);
    m = state_msg(&c, 3, 0, x2, FC_CAN_LINK_TICK_MAX);
    CHECK(fc_can_link_accept(&lt, &m, FC_CAN_LINK_TICK_MAX) == FC_CAN_LINK_ACCEPTED);
}

int main(void)
{
    RUN(test_init_refusals);
    RUN(test_routing_stale_duplicates_and_not_available);
    RUN(test_timeout_loss_and_recovery);
    RUN(test_two_part_states_and_lockstep);
    RUN(test_bounded_pending_replaces_the_oldest);
    RUN(test_reference_table);
    RUN(test_edges);
    return tu_summary();
}
