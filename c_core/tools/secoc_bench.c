/* secoc_bench.c - the cost of authenticated frames on the host: ns per
 * fc_secoc_protect and per fc_secoc_unpack (a timing loop), and a loop for
 * valgrind --tool=callgrind (instructions per call with --toggle-collect).
 *
 *   cc -O2 -std=c99 -Ic_core/include -Ic_core/src c_core/tools/secoc_bench.c c_core/src/[a-z]*.c -lm -o secoc_bench
 *   ./secoc_bench time [N]              ns per protect, per verify, and per plain pack/unpack
 *   valgrind --tool=callgrind --toggle-collect=fc_secoc_protect ./secoc_bench loop 1000
 *   valgrind --tool=callgrind --toggle-collect=fc_secoc_unpack  ./secoc_bench loop 1000
 * The frame: example1's state frame (int24, 2 values, 8 bytes) with an 8-byte MAC (16 on the wire). */
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "pyfc/fc.h"

static double now_ns(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec * 1e9 + (double)t.tv_nsec;
}

int main(int argc, char **argv)
{
    const int timing = argc > 1 && !strcmp(argv[1], "time");
    const long n = argc > 2 ? atol(argv[2]) : 1000;
    fc_can_layout s, r;
    memset(&s, 0, sizeof s);
    memset(&r, 0, sizeof r);
    s.encoding = FC_CAN_INT24;
    s.n_values = 2;
    r.encoding = FC_CAN_INT16;
    r.n_values = 3;
    for (int k = 0; k < FC_CAN_MAX_VALUES; k++) {
        s.lsb[k] = (fc_real)0x1p-20;
        r.lsb[k] = (fc_real)0x1p-12;
    }
    fc_can_codec c;
    fc_secoc sec;
    const uint8_t key[16] = {0x2b, 0x7e, 0x15, 0x16, 0x28, 0xae, 0xd2, 0xa6, 0xab, 0xf7, 0x15, 0x88, 0x09, 0xcf, 0x4f, 0x3c};
    if (fc_can_codec_init(&c, &s, &r) != FC_OK || fc_secoc_init(&sec, key, 8) != FC_OK)
        return 1;
    const fc_real x[2] = {(fc_real)1.5, (fc_real)-0.25};
    fc_can_frame inner, out;
    fc_can_message m;
    volatile long sink = 0;
    double t0 = now_ns();
    for (long k = 0; k < n; k++) {
        (void)fc_can_pack_state(&c, 1, 0, x, (uint8_t)(k & 0xFF), &inner, NULL);
        sink += fc_can_unpack(&c, &inner, &m);
    }
    double t1 = now_ns();
    for (long k = 0; k < n; k++) {
        (void)fc_can_pack_state(&c, 1, 0, x, (uint8_t)(k & 0xFF), &inner, NULL);
        sink += fc_secoc_protect(&sec, &inner, k, &out);
    }
    double t2 = now_ns();
    for (long k = 0; k < n; k++) {
        (void)fc_can_pack_state(&c, 1, 0, x, (uint8_t)(k & 0xFF), &inner, NULL);
        (void)fc_secoc_protect(&sec, &inner, k, &out);
        sink += fc_secoc_unpack(&sec, &c, &out, k, &m, NULL);
    }
    double t3 = now_ns();
    if (sink != 0)
        return 1;
    if (timing) {
        const double plain = (t1 - t0) / (double)n, protect = (t2 - t1) / (double)n - plain / 2;
        const double verify = (t3 - t2) / (double)n - (t2 - t1) / (double)n;
        printf("pack+unpack (plain) %.0f ns; protect %.0f ns; verify (unpack + MAC) %.0f ns; "
               "protect + verify %.0f ns per frame (N = %ld)\n", plain, protect + plain / 2, verify, protect + plain / 2 + verify, n);
    }
    return 0;
}
