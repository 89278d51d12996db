/* fuzz_can.c - the frame codec and the link table on arbitrary bytes.
 *
 * Properties (any failure aborts):
 *   - init: FC_OK only for layouts whose every code decodes finite; on error the codec
 *     is byte-identical;
 *   - unpack of any frame: FC_OK gives finite values, "not available" values read 0;
 *     on error the message is byte-identical; an accepted frame packs back to itself
 *     (same ID, length, bytes) when every value was available;
 *   - pack then unpack: the identity within lsb/2 (float32: to the nearest binary32)
 *     for every value marked in range, "not available" exactly for the others;
 *   - counter ticks: the latest tick <= now with that counter, or FC_E_CAN_TICK;
 *   - the link table never fails on a valid message, its counts add up, a snapshot
 *     gives finite values, weights in {0, a_ij} and ages >= 0. */
#include "fuzz_util.h"

static void draw_layout(fz_reader *r, fc_can_layout *l)
{
    l->encoding = fz_int(r, 1, 3);
    l->n_values = fz_int(r, 1, FC_CAN_MAX_VALUES);
    for (int k = 0; k < FC_CAN_MAX_VALUES; k++) {
        const uint8_t sel = fz_u8(r);
        l->lsb[k] = (sel & 3) ? (fc_real)ldexp(1.0, -(int)(sel >> 2) % 40) : fz_real(r, 1e-6, 1.0);
    }
}

static fc_real tol_of(fc_real v, fc_real lsb, int fd)
{
    if (fd) /* float32 rounding, or the value itself where it underflows */
        return (fc_real)(fabs((double)v) * 0x1p-24 + 0x1p-149);
    return lsb * (fc_real)0.5 * (fc_real)(1 + 1e-9) + (fc_real)fabs((double)v) * (fc_real)4 * (fc_real)DBL_EPSILON +
           (fc_real)0x1p-1074;
}

static void check_counter(fz_reader *r)
{
    const uint8_t counter = fz_u8(r);
    const long now = (long)(int64_t)fz_u64(r);
    long t = 42;
    const fc_status st = fc_can_counter_tick(counter, now, &t);
    if (st == FC_OK) {
        FZ_CHECK(t <= now && (unsigned long)now - (unsigned long)t < 256u && (uint8_t)((unsigned long)t & 255u) == counter,
                 "counter %u now %ld -> %ld", counter, now, t);
    } else {
        FZ_CHECK(st == FC_E_CAN_TICK && t == 42 && now < LONG_MIN + 255, "counter %u now %ld: %s", counter, now,
                 fc_status_name(st));
    }
}

static void check_round_trip(const fc_can_codec *c, fz_reader *r)
{
    const int state = fz_u8(r) & 1;
    const fc_can_group *g = state ? &c->state : &c->reference;
    const int agent = 1 + fz_u8(r) % FC_CAN_MAX_AGENT, part = fz_u8(r) % g->parts;
    fc_real v[FC_CAN_MAX_VALUES];
    for (int k = 0; k < FC_CAN_MAX_VALUES; k++)
        v[k] = fz_real(r, -1e5, 1e5);
    const uint8_t counter = fz_u8(r);
    fc_can_frame f;
    memset(&f, 0xA5, sizeof f);
    const fc_can_frame before = f;
    unsigned oor = 0;
    const fc_status st = state ? fc_can_pack_state(c, agent, part, v, counter, &f, &oor)
                               : fc_can_pack_reference(c, part, v, counter, &f, &oor);
    const int first = part * g->per_frame;
    const int count = g->layout.n_values - first < g->per_frame ? g->layout.n_values - first : g->per_frame;
    int finite = 1;
    for (int k = 0; k < count; k++)
        finite &= fz_finite(v[first + k]);
    if (st != FC_OK) {
        FZ_CHECK(st == FC_E_NONFINITE_INPUT && !finite, "pack: %s", fc_status_name(st));
        FZ_CHECK(memcmp(&f, &before, sizeof f) == 0, "pack wrote its frame on error");
        return;
    }
    FZ_CHECK(finite, "pack accepted a non-finite value");
    fc_can_message m;
    const fc_status su = fc_can_unpack(c, &f, &m);
    FZ_CHECK(su == FC_OK, "unpack of a packed frame: %s", fc_status_name(su));
    FZ_CHECK(m.kind == (state ? FC_CAN_KIND_STATE : FC_CAN_KIND_REFERENCE) && m.part == part &&
                 m.first == first && m.count == count && m.counter == counter && (!state || m.agent == agent),
             "header");
    FZ_CHECK(m.invalid == oor, "invalid %x, out of range %x", m.invalid, oor);
    for (int k = 0; k < count; k++) {
        if (oor & (1u << k)) {
            FZ_CHECK(m.value[k] == 0, "a value not available reads %g", (double)m.value[k]);
            continue;
        }
        const fc_real lsb = g->layout.lsb[first + k];
        FZ_CHECK(fabs((double)m.value[k] - (double)v[first + k]) <= (double)tol_of(v[first + k], lsb, g->fd),
                 "value %d: sent %.17g, got %.17g, lsb %g", k, (double)v[first + k], (double)m.value[k], (double)lsb);
    }
}

static void check_unpack(const fc_can_codec *c, fz_reader *r)
{
    fc_can_frame f;
    memset(&f, 0, sizeof f);
    const uint8_t sel = fz_u8(r);
    static const uint32_t ids[] = {FC_CAN_ID_SYNC, FC_CAN_ID_REFERENCE, FC_CAN_ID_REFERENCE + 1,
                                   FC_CAN_ID_STATE + 1, FC_CAN_ID_STATE + FC_CAN_STATE_PART_STRIDE + 3};
    f.id = (sel & 1) ? fz_u32(r) & 0x7FF : ids[(sel >> 1) % 5];
    f.fd = fz_u8(r) & 1;
    f.dlc = (uint8_t)(fz_u8(r) % (FC_CAN_MAX_DATA + 1));
    for (int k = 0; k < FC_CAN_MAX_DATA; k++)
        f.data[k] = fz_u8(r);
    if (sel & 2) { /* a valid check, as a forger would make it (the CRCs are public) */
        if (f.fd && f.dlc >= 2) {
            const uint16_t crc = fc_can_crc16(f.id, f.data, f.dlc - 2);
            f.data[f.dlc - 2] = (uint8_t)crc;
            f.data[f.dlc - 1] = (uint8_t)(crc >> 8);
        } else if (f.dlc >= 1) {
            f.data[f.dlc - 1] = fc_can_crc8(f.id, f.data, f.dlc - 1);
        }
    }
    fc_can_message m;
    memset(&m, 0x5A, sizeof m);
    const fc_can_message before = m;
    const fc_status st = fc_can_unpack(c, &f, &m);
    if (st != FC_OK) {
        FZ_CHECK(st == FC_E_CAN_ID || st == FC_E_CAN_DLC || st == FC_E_CAN_CRC, "%s", fc_status_name(st));
        FZ_CHECK(memcmp(&m, &before, sizeof m) == 0, "unpack wrote its message on error");
        return;
    }
    FZ_CHECK(m.count >= 0 && m.count <= FC_CAN_MAX_VALUES, "count %d", m.count);
    for (int k = 0; k < m.count; k++) {
        FZ_CHECK(fz_finite(m.value[k]), "value %d not finite", k);
        FZ_CHECK(!(m.invalid & (1u << k)) || m.value[k] == 0, "not available but %g", (double)m.value[k]);
    }
    if (m.kind == FC_CAN_KIND_SYNC || m.invalid)
        return;
    /* every value available: packing them again gives the same frame */
    const fc_can_group *g = m.kind == FC_CAN_KIND_STATE ? &c->state : &c->reference;
    fc_real v[FC_CAN_MAX_VALUES] = {0};
    for (int k = 0; k < m.count; k++)
        v[m.first + k] = m.value[k];
    fc_can_frame back;
    unsigned oor = 0;
    const fc_status sp = m.kind == FC_CAN_KIND_STATE ? fc_can_pack_state(c, m.agent, m.part, v, m.counter, &back, &oor)
                                                      : fc_can_pack_reference(c, m.part, v, m.counter, &back, &oor);
    FZ_CHECK(sp == FC_OK && oor == 0, "repack: %s, oor %x", fc_status_name(sp), oor);
    FZ_CHECK(back.id == f.id && back.dlc == f.dlc && back.fd == f.fd, "repack header");
    /* float32 payloads: a NaN never gets here, and -0/+0 and every finite binary32 come back
     * bit for bit; the padding must have been zero for the frame to be the same */
    int padding_zero = 1;
    const int used = g->fd ? 4 * m.count : (g->layout.encoding == FC_CAN_INT16 ? 2 : 3) * m.count;
    const int counter_at = g->fd ? 4 * g->layout.n_values : FC_CAN_CLASSIC_DLC - 2;
    for (int k = used; k < f.dlc - (g->fd ? 2 : 1); k++)
        if (k != counter_at && f.data[k] != 0)
            padding_zero = 0;
    if (padding_zero)
        FZ_CHECK(memcmp(back.data, f.data, f.dlc) == 0, "repacked bytes differ");
}

static void check_link(const fc_can_codec *c, fz_reader *r)
{
    fc_can_link_config cfg;
    memset(&cfg, 0, sizeof cfg);
    cfg.kind = FC_CAN_KIND_STATE;
    cfg.n_agents = fz_int(r, 2, 8);
    cfg.own = fz_int(r, 1, 8);
    cfg.n_slots = fz_int(r, 0, FC_CAN_LINK_MAX_SLOTS);
    for (int b = 0; b < FC_CAN_LINK_MAX_SLOTS; b++) {
        cfg.agent[b] = fz_int(r, 1, 8);
        cfg.weight[b] = fz_real(r, 0, 2);
    }
    cfg.timeout = (long)fz_int(r, 0, 10);
    static fc_can_link lt;
    memset(&lt, 0x33, sizeof lt);
    if (fc_can_link_init(&lt, &cfg, c) != FC_OK)
        return;
    long now = (long)(fz_u8(r) & 3) == 3 ? (long)(int64_t)fz_u64(r) : (long)fz_u8(r);
    const int n = lt.group.layout.n_values;
    for (int i = 0; i < 64 && r->n > 0; i++) {
        const uint8_t op = fz_u8(r);
        if ((op & 3) == 0) {
            if (now > LONG_MAX - 4)
                return;
            now += 1 + (op >> 6);
            fc_real x[FC_CAN_LINK_MAX_SLOTS * FC_CAN_MAX_VALUES], a[FC_CAN_LINK_MAX_SLOTS];
            long age[FC_CAN_LINK_MAX_SLOTS];
            const fc_status st = fc_can_link_snapshot(&lt, now, x, a, age);
            if (now < 0 || now > FC_CAN_LINK_TICK_MAX) {
                FZ_CHECK(st == FC_E_CAN_TICK, "snapshot at %ld: %s", now, fc_status_name(st));
                return;
            }
            FZ_CHECK(st == FC_OK, "snapshot: %s", fc_status_name(st));
            for (int b = 0; b < cfg.n_slots; b++) {
                FZ_CHECK(fz_all_finite(&x[b * n], (size_t)n), "slot %d value", b);
                FZ_CHECK(a[b] == 0 || a[b] == cfg.weight[b], "slot %d weight %g", b, (double)a[b]);
                FZ_CHECK(age[b] >= 0, "slot %d age %ld", b, age[b]);
            }
        } else {
            fc_real v[FC_CAN_MAX_VALUES];
            for (int k = 0; k < FC_CAN_MAX_VALUES; k++)
                v[k] = fz_real(r, -10, 10);
            fc_can_frame f;
            fc_can_message m;
            const int agent = 1 + (fz_u8(r) % 8), part = fz_u8(r) % lt.group.parts;
            const uint8_t counter = (uint8_t)(((unsigned long)now + (unsigned long)(op >> 5) - 3u) & 255u);
            if (fc_can_pack_state(c, agent, part, v, counter, &f, NULL) != FC_OK ||
                fc_can_unpack(c, &f, &m) != FC_OK)
                continue;
            const fc_can_link_stats s0 = lt.stats;
            const fc_can_link_outcome o = fc_can_link_accept(&lt, &m, now);
            const fc_can_link_stats s1 = lt.stats;
            const long moved = (s1.accepted - s0.accepted) + (s1.stale - s0.stale) +
                               (s1.out_of_range - s0.out_of_range) + (s1.own - s0.own) +
                               (s1.foreign - s0.foreign) + (s1.not_neighbour - s0.not_neighbour);
            FZ_CHECK(moved == (o == FC_CAN_LINK_IGNORED ? 0 : 1), "outcome %d moved %ld counts", (int)o, moved);
            FZ_CHECK(s1.replayed - s0.replayed <= s1.stale - s0.stale, "replayed counted outside stale");
        }
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    fz_reader r = {data, size};
    fc_can_layout st, ref;
    draw_layout(&r, &st);
    draw_layout(&r, &ref);
    fc_can_codec c;
    memset(&c, 0x77, sizeof c);
    const fc_can_codec before = c;
    const fc_status s = fc_can_codec_init(&c, &st, &ref);
    if (s != FC_OK) {
        FZ_CHECK(memcmp(&c, &before, sizeof c) == 0, "codec init wrote on error (%s)", fc_status_name(s));
        check_counter(&r);
        return 0;
    }
    for (int k = 0; k < st.n_values && st.encoding != FC_CAN_FLOAT32; k++)
        FZ_CHECK(fz_finite(st.lsb[k] * (fc_real)(st.encoding == FC_CAN_INT16 ? 32767 : 8388607)),
                 "lsb %g accepted but its top code overflows", (double)st.lsb[k]);
    while (r.n > 0) {
        switch (fz_u8(&r) % 4) {
        case 0: check_unpack(&c, &r); break;
        case 1: check_round_trip(&c, &r); break;
        case 2: check_counter(&r); break;
        default: check_link(&c, &r); break;
        }
    }
    return 0;
}
