/* fuzz_util.h - what every fuzz target shares: a reader that turns libFuzzer's
 * bytes into the core's arguments, and a check that aborts with a message.
 *
 * A real drawn from the bytes is a special value (NaN, +-Inf, +-0, the extremes,
 * a subnormal) one time in eight, else raw bits or a value in a plausible range:
 * raw bits alone almost never reach the code behind the validation. When the
 * bytes run out every draw reads 0. Host only (libFuzzer, clang). */
#ifndef PYFC_FUZZ_UTIL_H
#define PYFC_FUZZ_UTIL_H

#include <float.h>
#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "pyfc/fc.h"
#include "fc_math.h" /* FC_IS_FINITE, FC_REAL_MAX */

#ifdef FC_REAL_FLOAT
#define FZ_REAL_MIN FLT_MIN
#define FZ_EPS FLT_EPSILON
#else
#define FZ_REAL_MIN DBL_MIN
#define FZ_EPS DBL_EPSILON
#endif

typedef struct {
    const uint8_t *p;
    size_t n;
} fz_reader;

static inline uint8_t fz_u8(fz_reader *r)
{
    if (r->n == 0)
        return 0;
    r->n--;
    return *r->p++;
}

static inline uint32_t fz_u32(fz_reader *r)
{
    uint32_t v = 0;
    for (int k = 0; k < 4; k++)
        v = (v << 8) | fz_u8(r);
    return v;
}

static inline uint64_t fz_u64(fz_reader *r)
{
    return ((uint64_t)fz_u32(r) << 32) | fz_u32(r);
}

/* an integer in lo..hi, or (one time in 16) any int to reach the range checks */
static inline int fz_int(fz_reader *r, int lo, int hi)
{
    const uint8_t sel = fz_u8(r);
    if ((sel & 15) == 15)
        return (int)(int32_t)fz_u32(r);
    return lo + (int)(fz_u32(r) % (uint32_t)(hi - lo + 1));
}

static inline fc_real fz_bits(fz_reader *r)
{
#ifdef FC_REAL_FLOAT
    const uint32_t u = fz_u32(r);
    float v;
#else
    const uint64_t u = fz_u64(r);
    double v;
#endif
    memcpy(&v, &u, sizeof v);
    return v;
}

/* a real, mostly in [lo, hi] */
static inline fc_real fz_real(fz_reader *r, double lo, double hi)
{
    const uint8_t sel = fz_u8(r);
    switch (sel & 7) {
    case 0:
        switch ((sel >> 3) & 7) {
        case 0: return (fc_real)NAN;
        case 1: return (fc_real)INFINITY;
        case 2: return (fc_real)-INFINITY;
        case 3: return (fc_real)0.0;
        case 4: return (fc_real)-0.0;
        case 5: return FC_REAL_MAX;
        case 6: return -FC_REAL_MAX;
        default: return (fc_real)(FZ_REAL_MIN / 4); /* subnormal */
        }
    case 1:
        return fz_bits(r);
    default:
        return (fc_real)(lo + (hi - lo) * ((double)fz_u32(r) / 4294967295.0));
    }
}

static inline int fz_finite(fc_real v)
{
    return FC_IS_FINITE(v);
}

static inline int fz_all_finite(const fc_real *v, size_t n)
{
    for (size_t k = 0; k < n; k++)
        if (!FC_IS_FINITE(v[k]))
            return 0;
    return 1;
}

#define FZ_CHECK(cond, ...)                                                                        \
    do {                                                                                           \
        if (!(cond)) {                                                                             \
            fprintf(stderr, "%s:%d: property failed: %s: ", __FILE__, __LINE__, #cond);          \
            fprintf(stderr, __VA_ARGS__);                                                          \
            fputc('\n', stderr);                                                                   \
            abort();                                                                               \
        }                                                                                          \
    } while (0)

#endif /* PYFC_FUZZ_UTIL_H */
