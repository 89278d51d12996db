/* secoc_fw.c - instructions per authenticated frame on the Cortex-M4F: N windows
 * each of fc_secoc_protect, fc_secoc_unpack (verify) and, for comparison,
 * fc_can_pack_state and fc_can_unpack, on example1's state frame (int24, 2 values,
 * 8 bytes) with an 8-byte AES-128-CMAC (16 bytes on the wire). Built with CAN FD
 * frame buffers (FC_CAN_MAX_DATA 64), unlike main.c's classic-only firmware; run by
 * secoc_run.sh under qemu-system-arm -M mps2-an386 with the insncount plugin. Prints
 * "frame HEX" (the first secured frame: agent 1, tick 1000) and "done". */
#include <stdint.h>

#include "pyfc/fc.h"
#include "fw_startup.h"

#define N 16

volatile uint32_t fw_marker;
void fw_bench_begin(void);
void fw_bench_end(void);
void __attribute__((noinline)) fw_bench_begin(void) { fw_marker = 1u; }
void __attribute__((noinline)) fw_bench_end(void) { fw_marker = 2u; }

static fc_can_codec codec;
static fc_secoc sec;
static fc_can_frame inner[N], secured[N];
static fc_can_message msg;

int fw_main(void)
{
    fc_can_layout s = {0}, r = {0};
    s.encoding = FC_CAN_INT24;
    s.n_values = 2;
    r.encoding = FC_CAN_INT16;
    r.n_values = 3;
    for (int k = 0; k < FC_CAN_MAX_VALUES; k++) {
        s.lsb[k] = 0x1p-20f;
        r.lsb[k] = 0x1p-12f;
    }
    static const uint8_t key[16] = {0x2b, 0x7e, 0x15, 0x16, 0x28, 0xae, 0xd2, 0xa6,
                                    0xab, 0xf7, 0x15, 0x88, 0x09, 0xcf, 0x4f, 0x3c};
    if (fc_can_codec_init(&codec, &s, &r) != FC_OK || fc_secoc_init(&sec, key, 8) != FC_OK)
        return 1;
    const fc_real x[2] = {1.5f, -0.25f};
    int bad = 0;
    fw_put("bench calib 1\n");
    fw_bench_begin();
    fw_bench_end();
    fw_put("bench pack_state 16\n");
    for (int k = 0; k < N; k++) {
        fw_bench_begin();
        bad |= fc_can_pack_state(&codec, 1, 0, x, (uint8_t)(1000 + k), &inner[k], 0);
        fw_bench_end();
    }
    fw_put("bench protect 16\n");
    for (int k = 0; k < N; k++) {
        fw_bench_begin();
        bad |= fc_secoc_protect(&sec, &inner[k], 1000 + k, &secured[k]);
        fw_bench_end();
    }
    fw_put("bench unpack 16\n");
    for (int k = 0; k < N; k++) {
        fw_bench_begin();
        bad |= fc_can_unpack(&codec, &inner[k], &msg);
        fw_bench_end();
    }
    fw_put("bench verify 16\n");
    for (int k = 0; k < N; k++) {
        fw_bench_begin();
        bad |= fc_secoc_unpack(&sec, &codec, &secured[k], 1000 + k, &msg, 0);
        fw_bench_end();
    }
    /* the first secured frame, for a check against another AES-CMAC (tests/test_firmware.py) */
    static char line[8 + 2 * 64 + 2];
    static const char hex[] = "0123456789abcdef";
    int n = 0;
    for (const char *p = "frame "; *p; p++)
        line[n++] = *p;
    for (int i = 0; i < secured[0].dlc; i++) {
        line[n++] = hex[secured[0].data[i] >> 4];
        line[n++] = hex[secured[0].data[i] & 15u];
    }
    line[n++] = '\n';
    line[n] = '\0';
    fw_put(line);
    fw_put(bad ? "FAILED\n" : "done\n");
    return bad != 0;
}

