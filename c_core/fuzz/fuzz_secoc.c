/* fuzz_secoc.c - secured frames on arbitrary bytes.
 *
 * Properties (any failure aborts):
 *   - unpack of any frame under any now: FC_OK only if the frame is the protect of
 *     its own inner frame at the reconstructed tick (re-protecting gives the same
 *     bytes); on error *msg and *tick are byte-identical;
 *   - protect then unpack at the same tick: FC_OK, the same tick; one flipped bit of
 *     the secured frame (data or ID): never FC_OK. */
#include "fuzz_util.h"

static int same(const fc_can_frame *a, const fc_can_frame *b)
{
    return a->id == b->id && a->dlc == b->dlc && a->fd == b->fd && memcmp(a->data, b->data, a->dlc) == 0;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    fz_reader r = {data, size};
    uint8_t key[16];
    for (int i = 0; i < 16; i++)
        key[i] = fz_u8(&r);
    fc_secoc s;
    const int mac_bytes = fz_int(&r, FC_SECOC_MAC_MIN, FC_SECOC_MAC_MAX);
    if (fc_secoc_init(&s, key, mac_bytes) != FC_OK)
        return 0;
    fc_can_layout st, ref;
    memset(&st, 0, sizeof st);
    memset(&ref, 0, sizeof ref);
    st.encoding = fz_int(&r, 1, 3);
    st.n_values = fz_int(&r, 1, 4);
    ref.encoding = fz_int(&r, 1, 3);
    ref.n_values = fz_int(&r, 1, 5);
    for (int k = 0; k < FC_CAN_MAX_VALUES; k++)
        st.lsb[k] = ref.lsb[k] = (fc_real)0x1p-12;
    fc_can_codec c;
    if (fc_can_codec_init(&c, &st, &ref) != FC_OK)
        return 0;
    /* any frame */
    fc_can_frame f;
    memset(&f, 0, sizeof f);
    f.id = fz_u32(&r) & 0x7FFu;
    f.dlc = fz_u8(&r);
    f.fd = (uint8_t)(fz_u8(&r) & 1u);
    for (int i = 0; i < FC_CAN_MAX_DATA; i++)
        f.data[i] = fz_u8(&r);
    const long now = (long)(fz_u64(&r) >> 2);
    fc_can_message m, before;
    memset(&m, 0x5A, sizeof m);
    before = m;
    long t = -3;
    fc_status rc = fc_secoc_unpack(&s, &c, &f, now, &m, &t);
    if (rc != FC_OK) {
        FZ_CHECK(memcmp(&m, &before, sizeof m) == 0 && t == -3, "unpack changed its outputs on error %d", (int)rc);
    } else {
        fc_can_frame inner = f, again;
        inner.dlc = (uint8_t)(m.kind == FC_CAN_KIND_SYNC ? 1 : m.kind == FC_CAN_KIND_STATE ? c.state.dlc : c.reference.dlc);
        inner.fd = (uint8_t)(m.kind == FC_CAN_KIND_SYNC ? 0 : m.kind == FC_CAN_KIND_STATE ? c.state.fd : c.reference.fd);
        FZ_CHECK(fc_secoc_protect(&s, &inner, t, &again) == FC_OK && same(&again, &f), "an accepted frame is not a protect");
    }
    /* a genuine frame, then every single-bit flip */
    fc_real x[FC_CAN_MAX_VALUES];
    for (int k = 0; k < FC_CAN_MAX_VALUES; k++)
        x[k] = (fc_real)((int)fz_u8(&r) - 128) * (fc_real)0x1p-6;
    const long tick = (long)(fz_u32(&r) & 0xFFFFFFu);
    fc_can_frame inner, sec;
    if (fc_can_pack_state(&c, fz_int(&r, 1, 113), 0, x, (uint8_t)(tick & 0xFF), &inner, NULL) != FC_OK)
        return 0;
    FZ_CHECK(fc_secoc_protect(&s, &inner, tick, &sec) == FC_OK, "protect failed");
    FZ_CHECK(fc_secoc_unpack(&s, &c, &sec, tick, &m, &t) == FC_OK && t == tick, "round trip failed");
    const int bit = fz_int(&r, 0, 8 * sec.dlc + 10);
    if (bit >= 0 && bit < 8 * sec.dlc + 11) {
        fc_can_frame g = sec;
        if (bit < 8 * sec.dlc)
            g.data[bit / 8] = (uint8_t)(g.data[bit / 8] ^ (1u << (bit % 8)));
        else
            g.id ^= 1u << (bit - 8 * sec.dlc);
        rc = fc_secoc_unpack(&s, &c, &g, tick, &m, &t);
        FZ_CHECK(rc != FC_OK, "a flipped bit %d verified", bit);
    }
    return 0;
}
