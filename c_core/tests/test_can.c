/* test_can.c - the frame codec in C (under the sanitizers): round trips, every
 * single-bit error caught, IDs outside the protocol refused, counters. */
#include <math.h>
#include <string.h>

#include "pyfc/fc.h"
#include "test_util.h"

#define R(x) ((fc_real)(x))

static void test_round_trip_and_layout(void)
{
    fc_can_codec c;
    fc_can_frame f;
    fc_can_message m;
    CHECK(fc_can_codec_init(&c, R(1) / R(4096), R(1) / R(4096)) == FC_OK);
    const fc_real x[3] = {R(0.6), R(-0.45), R(7.9)};
    CHECK(fc_can_pack_state(&c, 3, 0, x, 3, 200, &f) == FC_OK);
    CHECK(f.id == 0x103 && f.dlc == 8 && f.data[6] == 200);
    CHECK(f.data[7] == fc_can_crc8(f.id, f.data, 7));
    CHECK(fc_can_unpack(&c, &f, &m) == FC_OK);
    CHECK(m.kind == FC_CAN_KIND_STATE && m.agent == 3 && m.part == 0 && m.counter == 200);
    for (int k = 0; k < 3; k++)
        CHECKF(fabs((double)(m.value[k] - x[k])) <= 0.5 / 4096.0, "value %d", k);
    CHECK(fc_can_pack_state(&c, 5, 1, x, 1, 0, &f) == FC_OK && f.id == 0x185);
    CHECK(fc_can_pack_reference(&c, 1, x, 2, 9, &f) == FC_OK && f.id == 0x0F1);
    CHECK(fc_can_unpack(&c, &f, &m) == FC_OK && m.kind == FC_CAN_KIND_REFERENCE && m.part == 1);
    CHECK(fc_can_pack_sync(42, &f) == FC_OK && f.id == 0x080 && f.dlc == 1);
    CHECK(fc_can_unpack(&c, &f, &m) == FC_OK && m.kind == FC_CAN_KIND_SYNC && m.counter == 42);
    CHECK(fc_can_parts(3) == 1 && fc_can_parts(4) == 2 && fc_can_parts(5) == 2 && fc_can_parts(0) == 0);
}

static void test_refusals(void)
{
    fc_can_codec c;
    fc_can_frame f, before;
    CHECK(fc_can_codec_init(&c, R(0), R(1)) == FC_E_CAN_LSB);
    CHECK(fc_can_codec_init(&c, R(1) / R(4096), (fc_real)NAN) == FC_E_CAN_LSB);
    CHECK(fc_can_codec_init(&c, R(1) / R(4096), R(1) / R(4096)) == FC_OK);
    const fc_real big[1] = {R(8.0)}; /* 32768 counts: one past int16 */
    memset(&f, 0xA5, sizeof f);
    before = f;
    CHECK(fc_can_pack_state(&c, 1, 0, big, 1, 0, &f) == FC_E_CAN_RANGE);
    CHECK(memcmp(&f, &before, sizeof f) == 0);
    const fc_real nan1[1] = {(fc_real)NAN};
    CHECK(fc_can_pack_state(&c, 1, 0, nan1, 1, 0, &f) == FC_E_NONFINITE_INPUT);
    const fc_real one[1] = {R(1)};
    CHECK(fc_can_pack_state(&c, 0, 0, one, 1, 0, &f) == FC_E_CAN_AGENT);
    CHECK(fc_can_pack_state(&c, FC_CAN_MAX_AGENT + 1, 0, one, 1, 0, &f) == FC_E_CAN_AGENT);
    CHECK(fc_can_pack_state(&c, 1, 2, one, 1, 0, &f) == FC_E_CAN_PART);
    CHECK(fc_can_pack_state(&c, 1, 0, one, 4, 0, &f) == FC_E_CAN_VALUES);
}

static void test_every_single_bit_error_is_caught(void)
{
    fc_can_codec c;
    fc_can_frame f, g;
    fc_can_message m;
    CHECK(fc_can_codec_init(&c, R(1) / R(4096), R(1) / R(4096)) == FC_OK);
    const fc_real x[3] = {R(1.25), R(-3.5), R(0.001)};
    int missed = 0;
    for (int agent = 1; agent <= FC_CAN_MAX_AGENT; agent += 7) {
        CHECK(fc_can_pack_state(&c, agent, 0, x, 3, (uint8_t)agent, &f) == FC_OK);
        for (int bit = 0; bit < 64; bit++) {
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
    CHECKF(missed == 0, "%d corrupted frames passed", missed);
    g = f;
    g.dlc = 7;
    CHECK(fc_can_unpack(&c, &g, &m) == FC_E_CAN_DLC);
    const uint32_t foreign[] = {0x000, 0x07F, 0x081, 0x0F2, 0x100, 0x180, 0x172, 0x1F5, 0x200, 0x7FF};
    for (size_t i = 0; i < sizeof foreign / sizeof foreign[0]; i++) {
        g = f;
        g.id = foreign[i];
        CHECKF(fc_can_unpack(&c, &g, &m) == FC_E_CAN_ID, "id 0x%03x", (unsigned)foreign[i]);
    }
}

static void test_counter_tick(void)
{
    CHECK(fc_can_counter_tick(5, 5) == 5);
    CHECK(fc_can_counter_tick(4, 5) == 4);
    CHECK(fc_can_counter_tick(6, 5) == 5 - 255);
    CHECK(fc_can_counter_tick(255, 256) == 255);
    CHECK(fc_can_counter_tick(0, 1000) == 768);
    CHECK(fc_can_counter_tick(255, -255) == -257); /* -257 is 255 mod 256 */
}

int main(void)
{
    RUN(test_round_trip_and_layout);
    RUN(test_refusals);
    RUN(test_every_single_bit_error_is_caught);
    RUN(test_counter_tick);
    return tu_summary();
}
