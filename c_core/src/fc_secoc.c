/* fc_secoc.c - authenticated protocol frames (see fc_secoc.h). */
#include "pyfc/fc_secoc.h"

#include "pyfc/fc_can_link.h" /* FC_CAN_LINK_TICK_MAX */

static const uint8_t FD_LENGTHS[] = {0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64};

int fc_secoc_length(int inner_dlc, int mac_bytes)
{
    if (inner_dlc < 0 || mac_bytes < 0)
        return -1;
    for (size_t i = 0; i < sizeof FD_LENGTHS; i++)
        if (FD_LENGTHS[i] >= inner_dlc + mac_bytes)
            return FD_LENGTHS[i];
    return -1;
}

static int is_can_length(int dlc)
{
    for (size_t i = 0; i < sizeof FD_LENGTHS; i++)
        if (FD_LENGTHS[i] == dlc)
            return 1;
    return 0;
}

static int fits(int inner_dlc, int mac_bytes)
{
    const int len = fc_secoc_length(inner_dlc, mac_bytes);
    return len >= 0 && len <= FC_CAN_MAX_DATA;
}

static fc_status check_mac_bytes(int mac_bytes)
{
    if (mac_bytes < FC_SECOC_MAC_MIN || mac_bytes > FC_SECOC_MAC_MAX)
        return FC_E_AUTH_MAC_BYTES;
    if (!fits(FC_CAN_CLASSIC_DLC, mac_bytes))
        return FC_E_AUTH_FD;
    return FC_OK;
}

fc_status fc_secoc_init(fc_secoc *s, const uint8_t key[FC_AES_KEY], int mac_bytes)
{
    if (!s || !key)
        return FC_E_NULL;
    const fc_status st = check_mac_bytes(mac_bytes);
    if (st != FC_OK)
        return st;
    /* every check is done: written in place (no copy of the key schedule on the stack) */
    s->mac_bytes = mac_bytes;
    s->mac_fn = 0;
    s->mac_ctx = 0;
    (void)fc_cmac_init(&s->cmac, key);
    s->ready = 1;
    return FC_OK;
}

fc_status fc_secoc_init_custom(fc_secoc *s, fc_secoc_mac_fn fn, void *ctx, int mac_bytes)
{
    if (!s || !fn)
        return FC_E_NULL;
    const fc_status st = check_mac_bytes(mac_bytes);
    if (st != FC_OK)
        return st;
    s->mac_bytes = mac_bytes;
    s->mac_fn = fn;
    s->mac_ctx = ctx;
    s->cmac.aes.ready = 0; /* the built-in MAC is not used */
    s->ready = 1;
    return FC_OK;
}

fc_status fc_secoc_check_codec(const fc_secoc *s, const fc_can_codec *c)
{
    if (!s || !c)
        return FC_E_NULL;
    if (s->ready != 1 || c->state.parts < 1 || c->reference.parts < 1)
        return FC_E_NOT_INITIALISED;
    if (!fits(1, s->mac_bytes) || !fits(c->state.dlc, s->mac_bytes) || !fits(c->reference.dlc, s->mac_bytes))
        return FC_E_AUTH_FD;
    return FC_OK;
}

/* the MAC of ID || data[0..covered-1] || tick into mac[16] */
static fc_status mac_of(const fc_secoc *s, uint32_t id, const uint8_t *data, int covered, long tick,
                        uint8_t mac[FC_AES_BLOCK])
{
    uint8_t msg[2 + FC_CAN_MAX_DATA + FC_SECOC_FRESHNESS];
    size_t n = 0;
    msg[n++] = (uint8_t)((id >> 8) & 0x07u);
    msg[n++] = (uint8_t)(id & 0xFFu);
    for (int i = 0; i < covered; i++)
        msg[n++] = data[i];
    const uint64_t fresh = (uint64_t)tick;
    for (int b = FC_SECOC_FRESHNESS - 1; b >= 0; b--)
        msg[n++] = (uint8_t)(fresh >> (8 * b));
    if (s->mac_fn)
        return s->mac_fn(s->mac_ctx, msg, n, mac);
    return fc_cmac_compute(&s->cmac, msg, n, mac);
}

fc_status fc_secoc_protect(const fc_secoc *s, const fc_can_frame *inner, long tick, fc_can_frame *out)
{
    if (!s || !inner || !out)
        return FC_E_NULL;
    if (s->ready != 1)
        return FC_E_NOT_INITIALISED;
    if (tick < 0)
        return FC_E_CAN_TICK;
    if (!is_can_length(inner->dlc) || inner->dlc > FC_CAN_MAX_DATA || (!inner->fd && inner->dlc > 8))
        return FC_E_CAN_DLC;
    if (!fits(inner->dlc, s->mac_bytes))
        return FC_E_AUTH_FD;
    const int len = fc_secoc_length(inner->dlc, s->mac_bytes), covered = len - s->mac_bytes;
    fc_can_frame f;
    f.id = inner->id;
    f.dlc = (uint8_t)len;
    f.fd = 1;
    for (int i = 0; i < FC_CAN_MAX_DATA; i++)
        f.data[i] = i < inner->dlc ? inner->data[i] : 0u;
    uint8_t mac[FC_AES_BLOCK];
    const fc_status st = mac_of(s, f.id, f.data, covered, tick, mac);
    if (st != FC_OK)
        return st;
    for (int i = 0; i < s->mac_bytes; i++)
        f.data[covered + i] = mac[i];
    *out = f;
    return FC_OK;
}

fc_status fc_secoc_unpack(const fc_secoc *s, const fc_can_codec *c, const fc_can_frame *f, long now,
                          fc_can_message *msg, long *tick)
{
    if (!s || !c || !f || !msg)
        return FC_E_NULL;
    if (s->ready != 1 || c->state.parts < 1 || c->reference.parts < 1)
        return FC_E_NOT_INITIALISED;
    if (now < 0 || now > FC_CAN_LINK_TICK_MAX)
        return FC_E_CAN_TICK;
    const uint32_t id = f->id;
    int inner_dlc, inner_fd;
    long ahead = 1;
    if (id == FC_CAN_ID_SYNC) {
        inner_dlc = 1;
        inner_fd = 0;
        ahead = FC_SECOC_SYNC_AHEAD;
    } else if (id >= FC_CAN_ID_REFERENCE && id < FC_CAN_ID_REFERENCE + (uint32_t)c->reference.parts) {
        inner_dlc = c->reference.dlc;
        inner_fd = c->reference.fd;
    } else if (id >= FC_CAN_ID_STATE && id < FC_CAN_ID_STATE + FC_CAN_STATE_PART_STRIDE * (uint32_t)c->state.parts) {
        inner_dlc = c->state.dlc;
        inner_fd = c->state.fd;
    } else {
        return FC_E_CAN_ID;
    }
    if (!fits(inner_dlc, s->mac_bytes))
        return FC_E_AUTH_FD;
    const int len = fc_secoc_length(inner_dlc, s->mac_bytes), covered = len - s->mac_bytes;
    if (f->fd != 1 || f->dlc != len)
        return FC_E_CAN_DLC;
    fc_can_frame in;
    in.id = id;
    in.dlc = (uint8_t)inner_dlc;
    in.fd = (uint8_t)inner_fd;
    for (int i = 0; i < FC_CAN_MAX_DATA; i++)
        in.data[i] = i < inner_dlc ? f->data[i] : 0u;
    fc_can_message m;
    fc_status st = fc_can_unpack(c, &in, &m);
    if (st != FC_OK)
        return st;
    long t;
    if (fc_can_counter_tick(m.counter, now + ahead, &t) != FC_OK || t < 0)
        return FC_E_AUTH; /* a tick before the run's first: never sent */
    uint8_t mac[FC_AES_BLOCK];
    st = mac_of(s, id, f->data, covered, t, mac);
    if (st != FC_OK)
        return st;
    unsigned diff = 0; /* every byte compared, whatever the first difference */
    for (int i = 0; i < s->mac_bytes; i++)
        diff |= (unsigned)(mac[i] ^ f->data[covered + i]);
    if (diff != 0)
        return FC_E_AUTH;
    *msg = m;
    if (tick)
        *tick = t;
    return FC_OK;
}
