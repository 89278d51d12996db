/* test_secoc.c - AES-128 (FIPS-197 Appendix B and C.1), AES-CMAC (RFC 4493's four
 * vectors), and secured frames: round trip, every flipped bit, freshness, replays,
 * a custom MAC function, the classic-only build's refusal. */
#include <string.h>

#include "pyfc/fc.h"
#include "test_util.h"

#define R(x) ((fc_real)(x))

static void hex(const char *s, uint8_t *out, size_t n)
{
    for (size_t i = 0; i < n; i++) {
        unsigned v = 0;
        for (int j = 0; j < 2; j++) {
            const char c = s[2 * i + (size_t)j];
            v = 16u * v + (unsigned)(c <= '9' ? c - '0' : c - 'a' + 10);
        }
        out[i] = (uint8_t)v;
    }
}

static const char *RFC_KEY = "2b7e151628aed2a6abf7158809cf4f3c";

static void test_aes_fips197(void)
{
    uint8_t key[16], in[16], want[16], out[16];
    fc_aes128 a;
    /* Appendix C.1 */
    hex("000102030405060708090a0b0c0d0e0f", key, 16);
    hex("00112233445566778899aabbccddeeff", in, 16);
    hex("69c4e0d86a7b0430d8cdb78070b4c55a", want, 16);
    CHECK(fc_aes128_init(&a, key) == FC_OK);
    CHECK(fc_aes128_encrypt(&a, in, out) == FC_OK && memcmp(out, want, 16) == 0);
    /* Appendix B (the cipher example), in place; and its last round key (A.1) */
    hex(RFC_KEY, key, 16);
    hex("3243f6a8885a308d313198a2e0370734", out, 16);
    hex("3925841d02dc09fbdc118597196a0b32", want, 16);
    CHECK(fc_aes128_init(&a, key) == FC_OK);
    CHECK(fc_aes128_encrypt(&a, out, out) == FC_OK && memcmp(out, want, 16) == 0);
    hex("d014f9a8c9ee2589e13f0cc8b6630ca6", want, 16);
    CHECK(memcmp(a.rk + 160, want, 16) == 0);
}

static void test_cmac_rfc4493(void)
{
    uint8_t key[16], msg[64], want[16], mac[16];
    hex(RFC_KEY, key, 16);
    hex("6bc1bee22e409f96e93d7e117393172aae2d8a571e03ac9c9eb76fac45af8e51"
        "30c81c46a35ce411e5fbc1191a0a52eff69f2445df4f9b17ad2b417be66c3710", msg, 64);
    fc_cmac c;
    CHECK(fc_cmac_init(&c, key) == FC_OK);
    hex("fbeed618357133667c85e08f7236a8de", want, 16);
    CHECK(memcmp(c.k1, want, 16) == 0);
    hex("f7ddac306ae266ccf90bc11ee46d513b", want, 16);
    CHECK(memcmp(c.k2, want, 16) == 0);
    const size_t lens[4] = {0, 16, 40, 64};
    const char *macs[4] = {"bb1d6929e95937287fa37d129b756746", "070a16b46b4d4144f79bdd9dd04a287c",
                           "dfa66747de9ae63030ca32611497c827", "51f0bebf7e3b9d92fc49741779363cfe"};
    for (int i = 0; i < 4; i++) {
        hex(macs[i], want, 16);
        CHECKF(fc_cmac_compute(&c, lens[i] ? msg : NULL, lens[i], mac) == FC_OK && memcmp(mac, want, 16) == 0,
               "length %zu", lens[i]);
    }
}

static void test_lengths(void)
{
    CHECK(fc_secoc_length(8, 8) == 16 && fc_secoc_length(1, 8) == 12 && fc_secoc_length(1, 4) == 5);
    CHECK(fc_secoc_length(16, 8) == 24 && fc_secoc_length(20, 8) == 32 && fc_secoc_length(24, 16) == 48);
    CHECK(fc_secoc_length(8, 4) == 12 && fc_secoc_length(60, 8) == -1 && fc_secoc_length(-1, 8) == -1);
}

#if FC_CAN_MAX_DATA >= 16
static fc_can_codec codec_of(int state_enc, int n)
{
    fc_can_layout s, r;
    memset(&s, 0, sizeof s);
    memset(&r, 0, sizeof r);
    s.encoding = state_enc;
    s.n_values = n;
    r.encoding = FC_CAN_INT16;
    r.n_values = n + 1;
    for (int k = 0; k < FC_CAN_MAX_VALUES; k++)
        s.lsb[k] = r.lsb[k] = R(1) / R(4096);
    fc_can_codec c;
    CHECK(fc_can_codec_init(&c, &s, &r) == FC_OK);
    return c;
}

static void secured_state(const fc_secoc *s, const fc_can_codec *c, long tick, fc_can_frame *out)
{
    const fc_real x[3] = {R(1.5), R(-0.25), R(0.125)};
    fc_can_frame inner;
    CHECK(fc_can_pack_state(c, 2, 0, x, (uint8_t)(tick & 0xFF), &inner, NULL) == FC_OK);
    CHECK(fc_secoc_protect(s, &inner, tick, out) == FC_OK);
}

static void test_round_trip_and_layout(void)
{
    uint8_t key[16];
    hex(RFC_KEY, key, 16);
    const int encs[3] = {FC_CAN_INT16, FC_CAN_INT24, FC_CAN_FLOAT32};
    for (int e = 0; e < 3; e++) {
        const fc_can_codec c = codec_of(encs[e], 2);
        for (int m = FC_SECOC_MAC_MIN; m <= FC_SECOC_MAC_MAX; m += 4) {
            fc_secoc s;
            CHECK(fc_secoc_init(&s, key, m) == FC_OK && fc_secoc_check_codec(&s, &c) == FC_OK);
            const long tick = 1000;
            const fc_real x[2] = {R(1.5), R(-0.25)};
            fc_can_frame inner, sec;
            CHECK(fc_can_pack_state(&c, 2, 0, x, (uint8_t)(tick & 0xFF), &inner, NULL) == FC_OK);
            CHECK(fc_secoc_protect(&s, &inner, tick, &sec) == FC_OK);
            CHECK(sec.fd == 1 && sec.dlc == fc_secoc_length(inner.dlc, m) && sec.id == inner.id);
            CHECK(memcmp(sec.data, inner.data, inner.dlc) == 0); /* the inner frame unchanged */
            for (int i = inner.dlc; i < sec.dlc - m; i++)
                CHECK(sec.data[i] == 0);
            /* the MAC: CMAC over ID (BE) || inner || padding || tick (BE), truncated */
            uint8_t msg[2 + 64 + 8], mac[16];
            size_t n = 0;
            msg[n++] = (uint8_t)(inner.id >> 8);
            msg[n++] = (uint8_t)(inner.id & 0xFF);
            for (int i = 0; i < sec.dlc - m; i++)
                msg[n++] = sec.data[i];
            for (int b = 7; b >= 0; b--)
                msg[n++] = (uint8_t)((uint64_t)tick >> (8 * b));
            CHECK(fc_cmac_compute(&s.cmac, msg, n, mac) == FC_OK);
            CHECK(memcmp(sec.data + sec.dlc - m, mac, (size_t)m) == 0);
            fc_can_message msgd;
            long t = -1;
            /* received in the same tick, and one tick earlier (the sender ahead) */
            CHECK(fc_secoc_unpack(&s, &c, &sec, tick, &msgd, &t) == FC_OK && t == tick);
            CHECK(msgd.kind == FC_CAN_KIND_STATE && msgd.agent == 2 && msgd.value[0] == R(1.5));
            CHECK(fc_secoc_unpack(&s, &c, &sec, tick - 1, &msgd, &t) == FC_OK && t == tick);
            /* 255 ticks late: still its tick (the link table calls it stale); 256 late: another tick */
            CHECK(fc_secoc_unpack(&s, &c, &sec, tick + 254, &msgd, &t) == FC_OK && t == tick);
            CHECK(fc_secoc_unpack(&s, &c, &sec, tick + 255, &msgd, &t) == FC_E_AUTH);
            CHECK(fc_secoc_unpack(&s, &c, &sec, tick + 256, &msgd, &t) == FC_E_AUTH);
            CHECK(fc_secoc_unpack(&s, &c, &sec, tick + 512, &msgd, &t) == FC_E_AUTH);
        }
    }
}

static void test_every_flipped_bit_fails(void)
{
    uint8_t key[16];
    hex(RFC_KEY, key, 16);
    const int encs[3] = {FC_CAN_INT16, FC_CAN_INT24, FC_CAN_FLOAT32};
    for (int e = 0; e < 3; e++) {
        const fc_can_codec c = codec_of(encs[e], 3 - (encs[e] == FC_CAN_INT24));
        fc_secoc s;
        CHECK(fc_secoc_init(&s, key, FC_SECOC_MAC_DEFAULT) == FC_OK);
        fc_can_frame sec;
        secured_state(&s, &c, 77, &sec);
        fc_can_message m, before;
        memset(&m, 0x3C, sizeof m);
        before = m;
        long t = -5;
        int failed = 0, auth = 0;
        for (int bit = 0; bit < 8 * sec.dlc; bit++) {
            fc_can_frame f = sec;
            f.data[bit / 8] = (uint8_t)(f.data[bit / 8] ^ (1u << (bit % 8)));
            const fc_status st = fc_secoc_unpack(&s, &c, &f, 77, &m, &t);
            failed += st != FC_OK;
            auth += st == FC_E_AUTH;
        }
        CHECKF(failed == 8 * sec.dlc, "encoding %d: %d of %d flips detected", encs[e], failed, 8 * sec.dlc);
        CHECK(auth >= 8 * (sec.dlc - c.state.dlc)); /* padding and MAC bits: the MAC fails */
        CHECK(memcmp(&m, &before, sizeof m) == 0 && t == -5);
        /* the ID's 11 bits too */
        for (int bit = 0; bit < 11; bit++) {
            fc_can_frame f = sec;
            f.id ^= 1u << bit;
            CHECK(fc_secoc_unpack(&s, &c, &f, 77, &m, &t) != FC_OK);
        }
        /* a classic frame, or the FD frame cut or lengthened */
        fc_can_frame f = sec;
        f.fd = 0;
        CHECK(fc_secoc_unpack(&s, &c, &f, 77, &m, &t) == FC_E_CAN_DLC);
        f = sec;
        f.dlc = (uint8_t)(sec.dlc == 16 ? 12 : 16);
        CHECK(fc_secoc_unpack(&s, &c, &f, 77, &m, &t) == FC_E_CAN_DLC);
        /* the unsecured frame itself, and a wrong key */
        fc_can_frame inner;
        const fc_real x[3] = {R(1.5), R(-0.25), R(0.125)};
        CHECK(fc_can_pack_state(&c, 2, 0, x, 77, &inner, NULL) == FC_OK);
        CHECK(fc_secoc_unpack(&s, &c, &inner, 77, &m, &t) == FC_E_CAN_DLC);
        uint8_t other[16];
        memcpy(other, key, 16);
        other[15] ^= 1u;
        fc_secoc wrong;
        CHECK(fc_secoc_init(&wrong, other, FC_SECOC_MAC_DEFAULT) == FC_OK);
        CHECK(fc_secoc_unpack(&wrong, &c, &sec, 77, &m, &t) == FC_E_AUTH);
        CHECK(memcmp(&m, &before, sizeof m) == 0 && t == -5);
    }
}

static void test_sync_and_reference(void)
{
    uint8_t key[16];
    hex(RFC_KEY, key, 16);
    const fc_can_codec c = codec_of(FC_CAN_INT24, 2);
    fc_secoc s;
    CHECK(fc_secoc_init(&s, key, 8) == FC_OK);
    fc_can_frame inner, sec;
    fc_can_message m;
    long t;
    CHECK(fc_can_pack_sync(44, &inner) == FC_OK && fc_secoc_protect(&s, &inner, 300, &sec) == FC_OK);
    CHECK(sec.dlc == 12 && sec.fd == 1);
    /* a SYNC may be far ahead of a lagging receiver: up to FC_SECOC_SYNC_AHEAD */
    CHECK(fc_secoc_unpack(&s, &c, &sec, 300 - FC_SECOC_SYNC_AHEAD, &m, &t) == FC_OK && t == 300);
    CHECK(fc_secoc_unpack(&s, &c, &sec, 300 + 127, &m, &t) == FC_OK && t == 300);
    CHECK(fc_secoc_unpack(&s, &c, &sec, 300 + 128, &m, &t) == FC_E_AUTH);
    const fc_real yr[3] = {R(2), R(0), R(0)};
    CHECK(fc_can_pack_reference(&c, 0, yr, 44, &inner, NULL) == FC_OK);
    CHECK(fc_secoc_protect(&s, &inner, 300, &sec) == FC_OK && sec.dlc == 16);
    CHECK(fc_secoc_unpack(&s, &c, &sec, 300, &m, &t) == FC_OK && m.kind == FC_CAN_KIND_REFERENCE);
    CHECK(fc_secoc_unpack(&s, &c, &sec, 301, &m, &t) == FC_OK && t == 300);
    /* a tick before 0 was never sent: counter 44 seen at now 0 would be tick -212 */
    CHECK(fc_can_pack_reference(&c, 0, yr, 44, &inner, NULL) == FC_OK);
    CHECK(fc_secoc_unpack(&s, &c, &sec, 0, &m, &t) == FC_E_AUTH);
    /* an ID the codec does not have (REFERENCE_1 with one reference part; a foreign ID) */
    fc_can_frame f = sec;
    f.id = FC_CAN_ID_REFERENCE + 1;
    CHECK(fc_secoc_unpack(&s, &c, &f, 300, &m, &t) == FC_E_CAN_ID);
    f.id = 0x7FF;
    CHECK(fc_secoc_unpack(&s, &c, &f, 300, &m, &t) == FC_E_CAN_ID);
}

typedef struct {
    int calls;
    uint8_t byte;
} fake_hw;

static fc_status fake_mac(void *ctx, const uint8_t *msg, size_t len, uint8_t mac[16])
{
    fake_hw *hw = (fake_hw *)ctx;
    hw->calls++;
    uint8_t x = hw->byte;
    for (size_t i = 0; i < len; i++)
        x = (uint8_t)(x ^ msg[i]);
    for (int i = 0; i < 16; i++)
        mac[i] = (uint8_t)(x + i);
    return FC_OK;
}

static fc_status failing_mac(void *ctx, const uint8_t *msg, size_t len, uint8_t mac[16])
{
    (void)ctx;
    (void)msg;
    (void)len;
    (void)mac;
    return FC_E_NULL;
}

static void test_custom_mac(void)
{
    const fc_can_codec c = codec_of(FC_CAN_INT16, 3);
    fake_hw hw = {0, 0xA5};
    fc_secoc s;
    CHECK(fc_secoc_init_custom(&s, fake_mac, &hw, 6) == FC_OK);
    fc_can_frame sec;
    secured_state(&s, &c, 9, &sec);
    CHECK(hw.calls == 1 && sec.dlc == 16);
    /* the frame carries the custom MAC's first 6 bytes */
    uint8_t x = 0xA5;
    const uint8_t head[2] = {0x01, 0x02}; /* agent 2, part 0: ID 0x102 */
    x = (uint8_t)(x ^ head[0] ^ head[1]);
    for (int i = 0; i < 10; i++)
        x = (uint8_t)(x ^ sec.data[i]);
    x = (uint8_t)(x ^ 9); /* the tick's last byte */
    for (int i = 0; i < 6; i++)
        CHECK(sec.data[10 + i] == (uint8_t)(x + i));
    fc_can_message m;
    long t;
    CHECK(fc_secoc_unpack(&s, &c, &sec, 9, &m, &t) == FC_OK && hw.calls == 2 && t == 9);
    /* the built-in CMAC does not verify it */
    uint8_t key[16] = {0};
    fc_secoc cm;
    CHECK(fc_secoc_init(&cm, key, 6) == FC_OK && fc_secoc_unpack(&cm, &c, &sec, 9, &m, &t) == FC_E_AUTH);
    /* a failing MAC function's status comes back, the outputs untouched */
    fc_secoc bad;
    CHECK(fc_secoc_init_custom(&bad, failing_mac, NULL, 8) == FC_OK);
    fc_can_frame out, before;
    memset(&out, 0x11, sizeof out);
    before = out;
    CHECK(fc_secoc_protect(&bad, &sec, 9, &out) == FC_E_NULL && memcmp(&out, &before, sizeof out) == 0);
}
#endif

static void test_classic_only_build_refuses(void)
{
    uint8_t key[16] = {0};
    fc_secoc s;
#if FC_CAN_MAX_DATA < 12
    CHECK(fc_secoc_init(&s, key, FC_SECOC_MAC_MIN) == FC_E_AUTH_FD);
    CHECK(fc_secoc_init(&s, key, FC_SECOC_MAC_DEFAULT) == FC_E_AUTH_FD);
#else
    CHECK(fc_secoc_init(&s, key, FC_SECOC_MAC_DEFAULT) == FC_OK);
#endif
    CHECK(fc_secoc_init(&s, key, 3) == FC_E_AUTH_MAC_BYTES && fc_secoc_init(&s, key, 17) == FC_E_AUTH_MAC_BYTES);
}

int main(void)
{
    RUN(test_aes_fips197);
    RUN(test_cmac_rfc4493);
    RUN(test_lengths);
#if FC_CAN_MAX_DATA >= 16
    RUN(test_round_trip_and_layout);
    RUN(test_every_flipped_bit_fails);
    RUN(test_sync_and_reference);
    RUN(test_custom_mac);
#endif
    RUN(test_classic_only_build_refuses);
    return tu_summary();
}
