/* test_can.c - the frame codec in C (under the sanitizers): the three
 * encodings' layouts and round trips, the reserved "not available" codes,
 * every single-bit error caught, IDs and formats outside the protocol
 * refused, counters. */
#include <math.h>
#include <string.h>

#include "pyfc/fc.h"
#include "test_util.h"
#include "fc_math.h" /* FC_REAL_MAX */

#define R(x) ((fc_real)(x))
#define LSB12 (R(1) / R(4096))

static fc_can_layout layout(int encoding, int n, fc_real lsb)
{
    fc_can_layout l;
    memset(&l, 0, sizeof l);
    l.encoding = encoding;
    l.n_values = n;
    for (int k = 0; k < FC_CAN_MAX_VALUES; k++)
        l.lsb[k] = lsb;
    return l;
}

static int codec(fc_can_codec *c, int state_enc, int n_state, fc_real state_lsb, int ref_enc, int n_ref,
                 fc_real ref_lsb)
{
    const fc_can_layout s = layout(state_enc, n_state, state_lsb), r = layout(ref_enc, n_ref, ref_lsb);
    return fc_can_codec_init(c, &s, &r) == FC_OK;
}

static int32_t le_signed(const uint8_t *p, int bytes)
{
    int64_t u = 0;
    for (int b = 0; b < bytes; b++)
        u |= (int64_t)p[b] << (8 * b);
    const int64_t sign = (int64_t)1 << (8 * bytes - 1);
    return (int32_t)(u >= sign ? u - 2 * sign : u);
}

static void test_int16_layout_and_round_trip(void)
{
    fc_can_codec c;
    fc_can_frame f;
    fc_can_message m;
    CHECK(codec(&c, FC_CAN_INT16, 4, LSB12, FC_CAN_INT16, 5, LSB12));
    CHECK(c.state.parts == 2 && c.state.per_frame == 3 && c.state.dlc == 8 && !c.state.fd);
    const fc_real x[4] = {R(0.6), R(-0.45), R(7.9), R(-1.25)};
    unsigned oor = 99;
    CHECK(fc_can_pack_state(&c, 3, 0, x, 200, &f, &oor) == FC_OK && oor == 0);
    CHECK(f.id == 0x103 && f.dlc == 8 && f.fd == 0 && f.data[6] == 200);
    CHECK(f.data[7] == fc_can_crc8(f.id, f.data, 7));
    CHECK(le_signed(f.data, 2) == (int32_t)lround(0.6 * 4096) && le_signed(f.data + 4, 2) == (int32_t)lround(7.9 * 4096));
    CHECK(fc_can_unpack(&c, &f, &m) == FC_OK);
    CHECK(m.kind == FC_CAN_KIND_STATE && m.agent == 3 && m.part == 0 && m.first == 0 && m.count == 3 &&
          m.counter == 200 && m.invalid == 0);
    for (int k = 0; k < 3; k++)
        CHECKF(fabs((double)(m.value[k] - x[k])) <= 0.5 / 4096.0, "value %d", k);
    CHECK(fc_can_pack_state(&c, 5, 1, x, 0, &f, NULL) == FC_OK && f.id == 0x185);
    CHECK(le_signed(f.data, 2) == -5120 && f.data[2] == 0 && f.data[3] == 0 && f.data[4] == 0 && f.data[5] == 0);
    CHECK(fc_can_unpack(&c, &f, &m) == FC_OK && m.part == 1 && m.first == 3 && m.count == 1 && m.value[0] == R(-1.25));
    const fc_real yr[5] = {R(2), R(0.5), R(-0.25), R(0.125), R(1)};
    CHECK(fc_can_pack_reference(&c, 1, yr, 9, &f, NULL) == FC_OK && f.id == 0x0F1);
    CHECK(fc_can_unpack(&c, &f, &m) == FC_OK && m.kind == FC_CAN_KIND_REFERENCE && m.part == 1 && m.first == 3 &&
          m.count == 2 && m.value[0] == R(0.125) && m.value[1] == R(1));
    CHECK(fc_can_pack_sync(42, &f) == FC_OK && f.id == 0x080 && f.dlc == 1 && f.fd == 0);
    CHECK(fc_can_unpack(&c, &f, &m) == FC_OK && m.kind == FC_CAN_KIND_SYNC && m.counter == 42);
}

static void test_per_value_lsb(void)
{
    fc_can_layout s = layout(FC_CAN_INT16, 3, LSB12), r = layout(FC_CAN_INT16, 4, LSB12);
    s.lsb[0] = R(1) / R(16384); /* x1 finer (+-2), x3 coarser (+-32) */
    s.lsb[2] = R(1) / R(1024);
    fc_can_codec c;
    CHECK(fc_can_codec_init(&c, &s, &r) == FC_OK);
    const fc_real x[3] = {R(1.5), R(7.0), R(31.0)};
    fc_can_frame f;
    fc_can_message m;
    unsigned oor = 99;
    CHECK(fc_can_pack_state(&c, 1, 0, x, 1, &f, &oor) == FC_OK && oor == 0);
    CHECK(le_signed(f.data, 2) == 1.5 * 16384 && le_signed(f.data + 2, 2) == 7 * 4096 && le_signed(f.data + 4, 2) == 31 * 1024);
    CHECK(fc_can_unpack(&c, &f, &m) == FC_OK && m.value[0] == x[0] && m.value[1] == x[1] && m.value[2] == x[2]);
}

static void test_int24(void)
{
    fc_can_codec c;
    fc_can_frame f;
    fc_can_message m;
    const fc_real lsb = R(1) / R(1048576); /* 2^-20: +-8 */
    CHECK(codec(&c, FC_CAN_INT24, 2, lsb, FC_CAN_INT24, 3, lsb));
    CHECK(c.state.parts == 1 && c.state.per_frame == 2 && c.state.dlc == 8 && !c.state.fd);
    CHECK(c.reference.parts == 2);
    const fc_real x[2] = {R(1.999999), R(-7.5)};
    CHECK(fc_can_pack_state(&c, 113, 0, x, 7, &f, NULL) == FC_OK && f.id == 0x171 && f.dlc == 8);
    CHECK(le_signed(f.data, 3) == (int32_t)lround(1.999999 * 1048576) && le_signed(f.data + 3, 3) == -7864320);
    CHECK(f.data[6] == 7 && f.data[7] == fc_can_crc8(f.id, f.data, 7));
    CHECK(fc_can_unpack(&c, &f, &m) == FC_OK && m.count == 2);
    CHECK(fabs((double)(m.value[0] - x[0])) <= 0.5 / 1048576.0 && m.value[1] == x[1]);
    const fc_can_layout five = layout(FC_CAN_INT24, 5, lsb), two = layout(FC_CAN_INT24, 2, lsb);
    CHECK(fc_can_codec_init(&c, &two, &five) == FC_E_CAN_VALUES); /* 5 values would need 3 frames */
    const fc_can_layout four = layout(FC_CAN_INT24, 4, lsb);
    CHECK(fc_can_codec_init(&c, &four, &two) == FC_OK && c.state.parts == 2);
}

#if FC_CAN_MAX_DATA >= 32 /* CAN FD frame buffers (the default) */
static void test_float32_fd(void)
{
    const int want[FC_CAN_MAX_VALUES + 1] = {0, 8, 12, 16, 20, 24, 32}; /* smallest FD length >= 4 n + 3 */
    for (int n = 1; n <= FC_CAN_MAX_VALUES; n++) {
        fc_can_codec c;
        CHECK(codec(&c, FC_CAN_FLOAT32, n, R(0), FC_CAN_FLOAT32, n, R(0)));
        CHECKF(c.state.dlc == want[n] && c.state.fd == 1 && c.state.parts == 1 && c.state.per_frame == n, "n %d", n);
    }
    fc_can_codec c;
    fc_can_frame f;
    fc_can_message m;
    CHECK(codec(&c, FC_CAN_FLOAT32, 3, R(0), FC_CAN_INT16, 4, LSB12));
    const fc_real x[3] = {R(0.1), R(-1e-30), R(12345.678)};
    unsigned oor = 99;
    CHECK(fc_can_pack_state(&c, 2, 0, x, 77, &f, &oor) == FC_OK && oor == 0);
    CHECK(f.id == 0x102 && f.fd == 1 && f.dlc == 16 && f.data[12] == 77 && f.data[13] == 0);
    const uint16_t crc = fc_can_crc16(f.id, f.data, 14);
    CHECK(f.data[14] == (crc & 0xFFu) && f.data[15] == (crc >> 8));
    CHECK(fc_can_unpack(&c, &f, &m) == FC_OK && m.count == 3 && m.invalid == 0 && m.counter == 77);
    for (int k = 0; k < 3; k++)
        CHECKF(m.value[k] == (fc_real)(float)x[k], "value %d: the nearest float32", k);
    const uint8_t le[4] = {0x00, 0x00, 0x80, 0x3F}; /* 1.0f, little-endian */
    const fc_real x1[3] = {R(1), R(1), R(1)};
    CHECK(fc_can_pack_state(&c, 2, 0, x1, 0, &f, NULL) == FC_OK && memcmp(f.data, le, 4) == 0);
    CHECK(fc_can_pack_state(&c, 2, 1, x, 0, &f, NULL) == FC_E_CAN_PART);
}

#else
/* a classic-CAN-only build (-DFC_CAN_MAX_DATA=8, the firmware example's) refuses every FD layout */
static void test_float32_fd(void)
{
    fc_can_codec c;
    for (int n = 1; n <= FC_CAN_MAX_VALUES; n++) {
        const fc_can_layout fd = layout(FC_CAN_FLOAT32, n, R(0)), classic = layout(FC_CAN_INT16, n, LSB12);
        CHECKF(fc_can_codec_init(&c, &fd, &classic) == FC_E_CAN_FD, "n %d", n);
        CHECKF(fc_can_codec_init(&c, &classic, &fd) == FC_E_CAN_FD, "n %d", n);
    }
}
#endif

static void test_out_of_range_is_sent_as_not_available(void)
{
    fc_can_codec c;
    fc_can_frame f;
    fc_can_message m;
    CHECK(codec(&c, FC_CAN_INT16, 3, LSB12, FC_CAN_INT24, 3, R(1) / R(1048576)));
    /* +-32767 counts are the range; 8.0 is 32768 counts, -8.0 is the reserved code itself */
    const fc_real x[3] = {R(8.0), R(-32767) * LSB12, R(-8.0)};
    unsigned oor = 0;
    CHECK(fc_can_pack_state(&c, 1, 0, x, 5, &f, &oor) == FC_OK && oor == 5u);
    CHECK(le_signed(f.data, 2) == -32768 && le_signed(f.data + 2, 2) == -32767 && le_signed(f.data + 4, 2) == -32768);
    CHECK(fc_can_unpack(&c, &f, &m) == FC_OK && m.invalid == 5u);
    CHECK(m.value[0] == R(0) && m.value[1] == R(-32767) * LSB12 && m.value[2] == R(0));
    /* and the positive end of the range, +32767 counts, is a value (a mutation test found it unpinned) */
    const fc_real top[3] = {R(32767) * LSB12, R(32766.5) * LSB12, R(32767.5) * LSB12};
    CHECK(fc_can_pack_state(&c, 1, 0, top, 5, &f, &oor) == FC_OK && oor == 4u);
    CHECK(le_signed(f.data, 2) == 32767 && fc_can_unpack(&c, &f, &m) == FC_OK && m.invalid == 4u);
    CHECK(m.value[0] == R(32767) * LSB12);
    const fc_real huge[3] = {R(1e30), R(-1e30), R(0)}; /* v / lsb overflows in float builds */
    CHECK(fc_can_pack_reference(&c, 0, huge, 1, &f, &oor) == FC_OK && oor == 3u);
    CHECK(le_signed(f.data, 3) == -8388608 && le_signed(f.data + 3, 3) == -8388608);
    CHECK(fc_can_unpack(&c, &f, &m) == FC_OK && m.invalid == 3u && m.value[0] == R(0) && m.value[1] == R(0));
    CHECK(fc_can_pack_reference(&c, 1, huge, 1, &f, &oor) == FC_OK && oor == 0 && le_signed(f.data, 3) == 0);
#if !defined(FC_REAL_FLOAT) && FC_CAN_MAX_DATA >= 32
    fc_can_codec fd;
    CHECK(codec(&fd, FC_CAN_FLOAT32, 2, R(0), FC_CAN_FLOAT32, 3, R(0)));
    const fc_real big[2] = {1e39, -3.5};
    CHECK(fc_can_pack_state(&fd, 1, 0, big, 3, &f, &oor) == FC_OK && oor == 1u);
    CHECK(f.data[0] == 0xFF && f.data[1] == 0xFF && f.data[2] == 0xFF && f.data[3] == 0xFF);
    CHECK(fc_can_unpack(&fd, &f, &m) == FC_OK && m.invalid == 1u && m.value[0] == 0.0 && m.value[1] == -3.5);
#endif
#if FC_CAN_MAX_DATA >= 32
    /* a finite state never gives a non-finite float32; a received inf (forged, valid CRC) is "not available" */
    fc_can_codec fd2;
    CHECK(codec(&fd2, FC_CAN_FLOAT32, 1, R(0), FC_CAN_FLOAT32, 3, R(0)));
    const fc_real one[1] = {R(1)};
    CHECK(fc_can_pack_state(&fd2, 1, 0, one, 3, &f, NULL) == FC_OK);
    f.data[0] = 0x00, f.data[1] = 0x00, f.data[2] = 0x80, f.data[3] = 0x7F; /* +inf */
    const uint16_t crc = fc_can_crc16(f.id, f.data, f.dlc - 2);
    f.data[f.dlc - 2] = (uint8_t)(crc & 0xFFu), f.data[f.dlc - 1] = (uint8_t)(crc >> 8);
    CHECK(fc_can_unpack(&fd2, &f, &m) == FC_OK && m.invalid == 1u && m.value[0] == R(0));
#endif
}

static void test_refusals(void)
{
    fc_can_codec c;
    fc_can_frame f, before;
    fc_can_layout ok = layout(FC_CAN_INT16, 2, LSB12), bad = ok;
    bad.encoding = 0;
    CHECK(fc_can_codec_init(&c, &bad, &ok) == FC_E_CAN_ENCODING);
    bad.encoding = 4;
    CHECK(fc_can_codec_init(&c, &ok, &bad) == FC_E_CAN_ENCODING);
    bad = ok, bad.n_values = 0;
    CHECK(fc_can_codec_init(&c, &bad, &ok) == FC_E_CAN_VALUES);
    bad.n_values = FC_CAN_MAX_VALUES + 1;
    CHECK(fc_can_codec_init(&c, &bad, &ok) == FC_E_CAN_VALUES);
    bad = ok, bad.lsb[1] = R(0);
    CHECK(fc_can_codec_init(&c, &bad, &ok) == FC_E_CAN_LSB);
    bad.lsb[1] = (fc_real)NAN;
    CHECK(fc_can_codec_init(&c, &ok, &bad) == FC_E_CAN_LSB);
    bad.lsb[1] = LSB12, bad.lsb[2] = R(-1); /* beyond n_values: not used, not checked */
    CHECK(fc_can_codec_init(&c, &ok, &bad) == FC_OK);
    CHECK(fc_can_codec_init(&c, NULL, &ok) == FC_E_NULL && fc_can_codec_init(NULL, &ok, &ok) == FC_E_NULL);
    fc_can_layout fd = layout(FC_CAN_FLOAT32, 6, R(-1)); /* float32: lsb unused */
    CHECK(fc_can_codec_init(&c, &fd, &fd) == (FC_CAN_MAX_DATA >= 32 ? FC_OK : FC_E_CAN_FD));
    CHECK(codec(&c, FC_CAN_INT16, 3, LSB12, FC_CAN_INT16, 3, LSB12));
    const fc_real nan3[3] = {R(1), (fc_real)NAN, R(1)};
    memset(&f, 0xA5, sizeof f);
    before = f;
    unsigned oor = 77;
    CHECK(fc_can_pack_state(&c, 1, 0, nan3, 0, &f, &oor) == FC_E_NONFINITE_INPUT);
    CHECK(fc_can_pack_reference(&c, 0, nan3, 0, &f, &oor) == FC_E_NONFINITE_INPUT);
    CHECK(memcmp(&f, &before, sizeof f) == 0 && oor == 77);
    const fc_real one[3] = {R(1), R(1), R(1)};
    CHECK(fc_can_pack_state(&c, 0, 0, one, 0, &f, NULL) == FC_E_CAN_AGENT);
    CHECK(fc_can_pack_state(&c, FC_CAN_MAX_AGENT + 1, 0, one, 0, &f, NULL) == FC_E_CAN_AGENT);
    CHECK(fc_can_pack_state(&c, 1, 1, one, 0, &f, NULL) == FC_E_CAN_PART);
    CHECK(fc_can_pack_state(&c, 1, -1, one, 0, &f, NULL) == FC_E_CAN_PART);
    CHECK(memcmp(&f, &before, sizeof f) == 0);
}

/* every single-bit flip of every frame kind fails the check; so does every relabel to another state ID */
static void test_every_single_bit_error_is_caught(void)
{
    const int enc[3] = {FC_CAN_INT16, FC_CAN_INT24, FC_CAN_FLOAT32};
    const int n_enc = FC_CAN_MAX_DATA >= 32 ? 3 : 2;
    int missed = 0;
    for (int e = 0; e < n_enc; e++) {
        fc_can_codec c;
        fc_can_frame f, g;
        fc_can_message m;
        CHECK(codec(&c, enc[e], 2, LSB12, enc[e], 3, LSB12));
        const fc_real x[3] = {R(1.25), R(-3.5), R(0.001)};
        for (int agent = 1; agent <= FC_CAN_MAX_AGENT; agent += 7) {
            CHECK(fc_can_pack_state(&c, agent, 0, x, (uint8_t)agent, &f, NULL) == FC_OK);
            for (int bit = 0; bit < 8 * f.dlc; bit++) {
                g = f;
                g.data[bit / 8] = (uint8_t)(g.data[bit / 8] ^ (1u << (bit % 8)));
                missed += fc_can_unpack(&c, &g, &m) != FC_E_CAN_CRC;
            }
            for (int other = 1; other <= FC_CAN_MAX_AGENT; other++) { /* delivered under another agent's ID */
                if (other == agent)
                    continue;
                g = f;
                g.id = (uint32_t)(0x100 + other);
                missed += fc_can_unpack(&c, &g, &m) != FC_E_CAN_CRC;
            }
        }
        for (int part = 0; part < c.reference.parts; part++) {
            CHECK(fc_can_pack_reference(&c, part, x, 9, &f, NULL) == FC_OK);
            for (int bit = 0; bit < 8 * f.dlc; bit++) {
                g = f;
                g.data[bit / 8] = (uint8_t)(g.data[bit / 8] ^ (1u << (bit % 8)));
                missed += fc_can_unpack(&c, &g, &m) != FC_E_CAN_CRC;
            }
        }
        CHECKF(missed == 0, "encoding %d: %d corrupted frames passed", enc[e], missed);
    }
}

#if FC_CAN_MAX_DATA >= 32
static void test_lengths_formats_and_ids_outside_the_protocol(void)
{
    fc_can_codec c, fd;
    fc_can_frame f, g;
    fc_can_message m;
    CHECK(codec(&c, FC_CAN_INT16, 2, LSB12, FC_CAN_INT16, 3, LSB12)); /* one part each */
    CHECK(codec(&fd, FC_CAN_FLOAT32, 2, R(0), FC_CAN_FLOAT32, 3, R(0)));
    const fc_real x[3] = {R(1), R(2), R(3)};
    CHECK(fc_can_pack_state(&c, 3, 0, x, 1, &f, NULL) == FC_OK);
    g = f, g.dlc = 7;
    CHECK(fc_can_unpack(&c, &g, &m) == FC_E_CAN_DLC);
    g = f, g.fd = 1; /* the same bytes as an FD frame */
    CHECK(fc_can_unpack(&c, &g, &m) == FC_E_CAN_DLC);
    CHECK(fc_can_unpack(&fd, &f, &m) == FC_E_CAN_DLC); /* a classic frame where FD is expected */
    CHECK(fc_can_pack_state(&fd, 3, 0, x, 1, &f, NULL) == FC_OK && f.dlc == 12);
    CHECK(fc_can_unpack(&c, &f, &m) == FC_E_CAN_DLC);
    g = f, g.fd = 0;
    CHECK(fc_can_unpack(&fd, &g, &m) == FC_E_CAN_DLC);
    CHECK(fc_can_pack_sync(1, &g) == FC_OK);
    g.fd = 1;
    CHECK(fc_can_unpack(&fd, &g, &m) == FC_E_CAN_DLC);
    /* with one part per group, the part-1 IDs are not this network's */
    const uint32_t foreign[] = {0x000, 0x07F, 0x081, 0x0F1, 0x0F2, 0x100, 0x180, 0x181, 0x172, 0x1F5, 0x200, 0x7FF};
    for (size_t i = 0; i < sizeof foreign / sizeof foreign[0]; i++) {
        g = f;
        g.id = foreign[i];
        CHECKF(fc_can_unpack(&fd, &g, &m) == FC_E_CAN_ID, "id 0x%03x", (unsigned)foreign[i]);
    }
}

#else
static void test_lengths_formats_and_ids_outside_the_protocol(void)
{
    fc_can_codec c;
    fc_can_frame f, g;
    fc_can_message m;
    CHECK(codec(&c, FC_CAN_INT16, 2, LSB12, FC_CAN_INT16, 3, LSB12));
    const fc_real x[2] = {R(1), R(2)};
    CHECK(fc_can_pack_state(&c, 3, 0, x, 1, &f, NULL) == FC_OK);
    g = f, g.dlc = 7;
    CHECK(fc_can_unpack(&c, &g, &m) == FC_E_CAN_DLC);
    g = f, g.fd = 1;
    CHECK(fc_can_unpack(&c, &g, &m) == FC_E_CAN_DLC);
    g = f, g.id = 0x183;
    CHECK(fc_can_unpack(&c, &g, &m) == FC_E_CAN_ID);
}
#endif

static void test_crc_values(void)
{
    /* golden values from crccheck (Crc8SaeJ1850, Crc16CcittFalse) over the head [ID & 0xFF, ID >> 8 & 7]
     * and the data; its check values: CRC-8 "123456789" = 0x4B, CRC-16 = 0x29B1 */
    const uint8_t d[4] = {1, 2, 3, 4};
    CHECK(fc_can_crc8(0x101, d, 4) == 0xE4);
    CHECK(fc_can_crc16(0x101, d, 4) == 0xECE2);
    CHECK(fc_can_crc16(0x0F0, (const uint8_t *)"123456789", 9) == 0xD7F4);
    /* no two 11-bit IDs share a CRC-16 for a payload: their difference is a nonzero polynomial of
     * degree < 16, never a multiple of the generator */
    int collisions = 0;
    for (uint32_t i = 0; i < 0x800; i += 3)
        for (uint32_t j = i + 1; j < 0x800; j += 5)
            collisions += fc_can_crc16(i, d, 4) == fc_can_crc16(j, d, 4);
    CHECK(collisions == 0);
}

/* Bitwise CRCs straight from their definitions (MSB first, no table), for known answers
 * independent of the codec's nibble tables. */
static uint8_t ref_crc8_reg(uint8_t crc, const uint8_t *b, int len)
{
    for (int i = 0; i < len; i++) {
        crc = (uint8_t)(crc ^ b[i]);
        for (int k = 0; k < 8; k++)
            crc = (uint8_t)(crc & 0x80u ? (unsigned)(crc << 1) ^ 0x1Du : (unsigned)(crc << 1));
    }
    return crc;
}

/* CRC-8 SAE J1850: init 0xFF, xorout 0xFF */
static unsigned ref_crc8(const uint8_t *b, int len) { return ref_crc8_reg(0xFF, b, len) ^ 0xFFu; }

static uint16_t ref_crc16_reg(uint16_t crc, const uint8_t *b, int len)
{
    for (int i = 0; i < len; i++) {
        crc = (uint16_t)(crc ^ (unsigned)b[i] << 8);
        for (int k = 0; k < 8; k++)
            crc = (uint16_t)(crc & 0x8000u ? (unsigned)(crc << 1) ^ 0x1021u : (unsigned)(crc << 1));
    }
    return crc;
}

/* the byte string the protocol's check covers: ID low byte, ID high 3 bits, then the data */
static int id_then_data(uint32_t id, const uint8_t *data, int len, uint8_t *out)
{
    out[0] = (uint8_t)(id & 0xFFu);
    out[1] = (uint8_t)((id >> 8) & 0x07u);
    memcpy(out + 2, data, (size_t)len);
    return len + 2;
}

static void test_crc_known_answers(void)
{
    const uint8_t *check = (const uint8_t *)"123456789";
    /* the catalogue's check values validate the reference first */
    CHECK(ref_crc8(check, 9) == 0x4Bu);
    CHECK(ref_crc16_reg(0xFFFF, check, 9) == 0x29B1);
    /* through the API: for each high byte exactly one low byte brings the CRC-8 register back
     * to its init 0xFF, so fc_can_crc8 over those IDs and "123456789" gives the check value */
    int ids = 0;
    for (uint32_t id = 0; id < 0x800; id++) {
        const uint8_t head[2] = {(uint8_t)(id & 0xFFu), (uint8_t)(id >> 8)};
        if (ref_crc8_reg(0xFF, head, 2) != 0xFF)
            continue;
        ids++;
        CHECKF(fc_can_crc8(id, check, 9) == 0x4B, "id 0x%03x", (unsigned)id);
    }
    CHECK(ids == 8);
    /* the API against the reference over the concatenation, random IDs, data and lengths
     * 0..62 (the longest FD check covers 62 bytes); IDs above 11 bits keep their low 11 */
    tu_seed(0xC0C0);
    uint8_t data[64], all[66];
    int bad8 = 0, bad16 = 0;
    for (int trial = 0; trial < 2000; trial++) {
        const uint32_t id = (uint32_t)tu_rand_u64() & (trial % 2 ? 0x7FFu : 0xFFFFFFFFu);
        const int len = tu_rand_int(0, 62);
        for (int i = 0; i < len; i++)
            data[i] = (uint8_t)tu_rand_u64();
        const int m = id_then_data(id, data, len, all);
        bad8 += fc_can_crc8(id, data, len) != ref_crc8(all, m);
        bad16 += fc_can_crc16(id, data, len) != ref_crc16_reg(0xFFFF, all, m);
    }
    CHECKF(bad8 == 0 && bad16 == 0, "%d CRC-8 and %d CRC-16 values differ from the reference", bad8, bad16);
    /* and a frame on the wire carries exactly those values */
    fc_can_codec c;
    fc_can_frame f;
    CHECK(codec(&c, FC_CAN_INT16, 2, LSB12, FC_CAN_INT16, 3, LSB12));
    const fc_real x[2] = {R(0.75), R(-0.5)};
    CHECK(fc_can_pack_state(&c, 9, 0, x, 33, &f, NULL) == FC_OK);
    int m = id_then_data(f.id, f.data, 7, all);
    CHECK(f.data[7] == ref_crc8(all, m));
#if FC_CAN_MAX_DATA >= 32
    CHECK(codec(&c, FC_CAN_FLOAT32, 2, R(0), FC_CAN_FLOAT32, 3, R(0)));
    CHECK(fc_can_pack_state(&c, 9, 0, x, 33, &f, NULL) == FC_OK && f.dlc == 12);
    m = id_then_data(f.id, f.data, 10, all);
    const uint16_t crc = ref_crc16_reg(0xFFFF, all, m);
    CHECK(f.data[10] == (crc & 0xFFu) && f.data[11] == (crc >> 8));
#endif
}

/* fc_can_message's documented zeros: agent 0 for SYNC and reference frames, count and
 * invalid 0 for SYNC, every value past count 0; after a state frame was decoded on the same
 * stack, so that stale fields would show (a mutation test found them unchecked). */
static void test_unpack_zeroes_what_a_frame_does_not_carry(void)
{
    fc_can_codec c;
    fc_can_frame st, sy, ref;
    fc_can_message m;
    CHECK(codec(&c, FC_CAN_INT16, 3, LSB12, FC_CAN_INT16, 4, LSB12));
    const fc_real x[3] = {R(8.0), R(1), R(2)}, yr[4] = {R(1), R(2), R(3), R(4)};
    CHECK(fc_can_pack_state(&c, 77, 0, x, 5, &st, NULL) == FC_OK);
    CHECK(fc_can_pack_sync(9, &sy) == FC_OK && fc_can_pack_reference(&c, 1, yr, 4, &ref, NULL) == FC_OK);
    for (int rep = 0; rep < 2; rep++) {
        CHECK(fc_can_unpack(&c, &st, &m) == FC_OK && m.agent == 77 && m.count == 3 && m.invalid == 1u);
        memset(&m, 0x5A, sizeof m);
        CHECK(fc_can_unpack(&c, &sy, &m) == FC_OK && m.kind == FC_CAN_KIND_SYNC && m.counter == 9);
        CHECK(m.agent == 0 && m.part == 0 && m.first == 0 && m.count == 0 && m.invalid == 0);
        for (int k = 0; k < FC_CAN_MAX_VALUES; k++)
            CHECK(m.value[k] == R(0));
        CHECK(fc_can_unpack(&c, &st, &m) == FC_OK);
        CHECK(fc_can_unpack(&c, &ref, &m) == FC_OK && m.kind == FC_CAN_KIND_REFERENCE && m.agent == 0 &&
              m.part == 1 && m.first == 3 && m.count == 1 && m.invalid == 0 && m.value[0] == R(4));
        for (int k = 1; k < FC_CAN_MAX_VALUES; k++)
            CHECK(m.value[k] == R(0));
    }
}

static long tick_of(uint8_t counter, long now)
{
    long t = 12345;
    CHECK(fc_can_counter_tick(counter, now, &t) == FC_OK);
    return t;
}

static void test_counter_tick(void)
{
    CHECK(tick_of(5, 5) == 5);
    CHECK(tick_of(4, 5) == 4);
    CHECK(tick_of(6, 5) == 5 - 255);
    CHECK(tick_of(255, 256) == 255);
    CHECK(tick_of(0, 1000) == 768);
    CHECK(tick_of(255, -255) == -257); /* -257 is 255 mod 256 */
    CHECK(tick_of(255, LONG_MAX) == LONG_MAX); /* LONG_MAX is 255 mod 256 */
    CHECK(tick_of(0, LONG_MIN) == LONG_MIN);   /* LONG_MIN is 0 mod 256 */
    /* regression (fuzzing, F1): LONG_MIN - 255 overflowed a signed long */
    long t = 7;
    CHECK(fc_can_counter_tick(1, LONG_MIN, &t) == FC_E_CAN_TICK && t == 7);
    CHECK(fc_can_counter_tick(255, LONG_MIN + 254, &t) == FC_E_CAN_TICK && t == 7);
    CHECK(fc_can_counter_tick(0, 0, NULL) == FC_E_NULL);
}

/* regression (fuzzing, F2): an lsb so large that a code decodes to +-Inf */
static void test_lsb_bound(void)
{
    fc_can_codec c;
    fc_can_layout st = {FC_CAN_INT16, 2, {R(1), R(1)}}, ref = {FC_CAN_INT24, 3, {R(1), R(1), R(1)}};
    st.lsb[1] = FC_REAL_MAX / R(32767);
    CHECK(fc_can_codec_init(&c, &st, &ref) == FC_OK);
    st.lsb[1] = FC_REAL_MAX / R(32000);
    CHECK(fc_can_codec_init(&c, &st, &ref) == FC_E_CAN_LSB);
    st.lsb[1] = R(1);
    ref.lsb[2] = FC_REAL_MAX / R(8388000);
    CHECK(fc_can_codec_init(&c, &st, &ref) == FC_E_CAN_LSB);
    ref.lsb[2] = FC_REAL_MAX / R(8388607);
    CHECK(fc_can_codec_init(&c, &st, &ref) == FC_OK);
    /* the largest code then decodes finite */
    fc_can_frame f;
    fc_can_message m;
    const fc_real yr[3] = {R(0), R(0), R(0.999) * FC_REAL_MAX};
    unsigned oor = 9;
    CHECK(fc_can_pack_reference(&c, 1, yr, 3, &f, &oor) == FC_OK && oor == 0);
    CHECK(fc_can_unpack(&c, &f, &m) == FC_OK && isfinite(m.value[0]) && !m.invalid);
}

#if FC_CAN_MAX_DATA >= 20
/* processor-in-the-loop frames: sensor 0x200 + a (n float32), actuator 0x280 + a (q(u), u) */
static void test_pil_sensor_and_actuator_frames(void)
{
    fc_can_frame f;
    fc_can_message m;
    const int want[5] = {0, 8, 12, 16, 20};
    for (int n = 1; n <= FC_MAX_ORDER && n <= 4; n++) {
        const fc_real x[4] = {R(0.6), R(-0.45), R(1e-30), R(3.25)};
        CHECKF(fc_can_pack_sensor(7, n, x, 200, &f) == FC_OK && f.id == 0x207 && f.fd == 1 && f.dlc == want[n],
               "n %d dlc %d", n, f.dlc);
        CHECK(f.data[4 * n] == 200);
        const uint16_t crc = fc_can_crc16(f.id, f.data, f.dlc - 2);
        CHECK(f.data[f.dlc - 2] == (crc & 0xFFu) && f.data[f.dlc - 1] == (crc >> 8));
        CHECK(fc_can_unpack_pil(n, &f, &m) == FC_OK && m.kind == FC_CAN_KIND_SENSOR && m.agent == 7 &&
              m.count == n && m.counter == 200 && m.invalid == 0);
        for (int k = 0; k < n; k++)
            CHECK(m.value[k] == (fc_real)(float)x[k]);
        CHECK(fc_can_unpack_pil(n == 1 ? 2 : n - 1, &f, &m) == FC_E_CAN_DLC || n == 1); /* another order */
    }
    CHECK(fc_can_pack_actuator(113, R(-0.25), R(-0.2371), 9, &f) == FC_OK && f.id == 0x2F1 && f.dlc == 12 && f.fd);
    CHECK(fc_can_unpack_pil(2, &f, &m) == FC_OK && m.kind == FC_CAN_KIND_ACTUATOR && m.agent == 113 &&
          m.count == 2 && m.value[0] == R(-0.25) && m.value[1] == (fc_real)(float)R(-0.2371) && m.counter == 9);
    /* the network codec does not know them, and the PIL decoder no network frame */
    fc_can_codec c;
    CHECK(codec(&c, FC_CAN_INT16, 2, LSB12, FC_CAN_INT16, 3, LSB12));
    CHECK(fc_can_unpack(&c, &f, &m) == FC_E_CAN_ID);
    fc_can_frame st;
    const fc_real x2[2] = {R(1), R(2)};
    CHECK(fc_can_pack_state(&c, 1, 0, x2, 0, &st, NULL) == FC_OK && fc_can_unpack_pil(2, &st, &m) == FC_E_CAN_ID);
    fc_can_frame g = f;
    g.id = 0x280; /* agent 0 */
    CHECK(fc_can_unpack_pil(2, &g, &m) == FC_E_CAN_ID);
    g.id = 0x281 + 113;
    CHECK(fc_can_unpack_pil(2, &g, &m) == FC_E_CAN_ID);
    g = f;
    g.fd = 0;
    CHECK(fc_can_unpack_pil(2, &g, &m) == FC_E_CAN_DLC);
    g = f;
    g.dlc = 16;
    CHECK(fc_can_unpack_pil(2, &g, &m) == FC_E_CAN_DLC);
    for (int bit = 0; bit < 8 * 12; bit++) { /* every single bit error of the whole frame */
        g = f;
        g.data[bit / 8] = (uint8_t)(g.data[bit / 8] ^ (1u << (bit % 8)));
        CHECKF(fc_can_unpack_pil(2, &g, &m) == FC_E_CAN_CRC, "bit %d", bit);
    }
    g = f;
    g.id = 0x282; /* delivered under another agent's ID */
    CHECK(fc_can_unpack_pil(2, &g, &m) == FC_E_CAN_CRC);
    /* a NaN on the wire reads as not available */
    g = f;
    g.data[4] = g.data[5] = g.data[6] = g.data[7] = 0xFF;
    const uint16_t crc = fc_can_crc16(g.id, g.data, 10);
    g.data[10] = (uint8_t)(crc & 0xFFu);
    g.data[11] = (uint8_t)(crc >> 8);
    CHECK(fc_can_unpack_pil(2, &g, &m) == FC_OK && m.invalid == 2 && m.value[1] == R(0));
    /* refusals: *out untouched */
    fc_can_frame keep = f;
    const fc_real bad[2] = {R(1), R(0) / R(0)};
    CHECK(fc_can_pack_sensor(1, 2, bad, 0, &f) == FC_E_NONFINITE_INPUT && memcmp(&f, &keep, sizeof f) == 0);
    CHECK(fc_can_pack_actuator(1, R(1) / R(0), R(0), 0, &f) == FC_E_NONFINITE_INPUT);
    CHECK(fc_can_pack_sensor(0, 2, x2, 0, &f) == FC_E_CAN_AGENT && fc_can_pack_sensor(114, 2, x2, 0, &f) == FC_E_CAN_AGENT);
    CHECK(fc_can_pack_actuator(0, R(0), R(0), 0, &f) == FC_E_CAN_AGENT);
    CHECK(fc_can_pack_sensor(1, 0, x2, 0, &f) == FC_E_CAN_VALUES);
    CHECK(fc_can_pack_sensor(1, FC_MAX_ORDER + 1, x2, 0, &f) == FC_E_CAN_VALUES);
    CHECK(fc_can_unpack_pil(0, &keep, &m) == FC_E_CAN_VALUES);
    CHECK(fc_can_pack_sensor(1, 2, NULL, 0, &f) == FC_E_NULL && fc_can_pack_actuator(1, R(0), R(0), 0, NULL) == FC_E_NULL);
    CHECK(fc_can_unpack_pil(2, NULL, &m) == FC_E_NULL && fc_can_unpack_pil(2, &keep, NULL) == FC_E_NULL);
    CHECK(memcmp(&f, &keep, sizeof f) == 0);
}
#else
static void test_pil_sensor_and_actuator_frames(void)
{
    fc_can_frame f;
    const fc_real x[2] = {R(1), R(2)};
    CHECK(fc_can_pack_actuator(1, R(0), R(0), 0, &f) == FC_E_CAN_FD); /* 12 bytes: no buffer for it */
    CHECK(fc_can_pack_sensor(1, 2, x, 0, &f) == FC_E_CAN_FD);
}
#endif

int main(void)
{
    RUN(test_int16_layout_and_round_trip);
    RUN(test_per_value_lsb);
    RUN(test_int24);
    RUN(test_float32_fd);
    RUN(test_out_of_range_is_sent_as_not_available);
    RUN(test_refusals);
    RUN(test_every_single_bit_error_is_caught);
    RUN(test_lengths_formats_and_ids_outside_the_protocol);
    RUN(test_crc_values);
    RUN(test_crc_known_answers);
    RUN(test_unpack_zeroes_what_a_frame_does_not_carry);
    RUN(test_counter_tick);
    RUN(test_lsb_bound);
    RUN(test_pil_sensor_and_actuator_frames);
    return tu_summary();
}
