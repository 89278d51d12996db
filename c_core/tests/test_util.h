/* test_util.h - tiny assertion helpers shared by the C tests (host only).
 *
 *   static void test_x(void) { CHECK(a == b); CHECKF(c < 1, "c=%g", (double)c); }
 *   int main(void) { RUN(test_x); return tu_summary(); }
 *
 * A test passes when none of its checks failed; tu_summary() prints
 * "N passed, M failed" as the last line and returns the exit status. */
#ifndef PYFC_TEST_UTIL_H
#define PYFC_TEST_UTIL_H

#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>

#if defined(__GNUC__)
#define TU_PRINTF(f, a) __attribute__((format(printf, f, a)))
#else
#define TU_PRINTF(f, a)
#endif

/* counters: [0] tests passed, [1] tests failed, [2] checks failed in the current test */
static inline int *tu_counters(void)
{
    static int c[3];
    return c;
}

static inline int tu_check(int ok, const char *expr, const char *file, int line)
{
    if (!ok) {
        if (tu_counters()[2]++ < 20)
            printf("  FAIL %s:%d: %s\n", file, line, expr);
    }
    return ok;
}

static inline TU_PRINTF(5, 6) int tu_checkf(int ok, const char *expr, const char *file, int line,
                                            const char *fmt, ...)
{
    if (!tu_check(ok, expr, file, line) && tu_counters()[2] <= 20) {
        va_list ap;
        va_start(ap, fmt);
        printf("       ");
        vprintf(fmt, ap);
        printf("\n");
        va_end(ap);
    }
    return ok;
}

/* CHECK(cond); CHECKF(cond, fmt, ...) adds a printf-style detail line on failure. */
#define CHECK(cond) tu_check((cond) ? 1 : 0, #cond, __FILE__, __LINE__)
#define CHECKF(cond, ...) tu_checkf((cond) ? 1 : 0, #cond, __FILE__, __LINE__, __VA_ARGS__)

/* tu_begin(); checks...; tu_end("name") counts one test, as RUN(fn) does for fn. */
static inline void tu_begin(void) { tu_counters()[2] = 0; }
static inline void tu_end(const char *name)
{
    int *c = tu_counters();
    if (c[2] == 0) {
        c[0]++;
    } else {
        c[1]++;
        printf("FAILED %s (%d failed checks)\n", name, c[2]);
    }
}
static inline void tu_run(void (*fn)(void), const char *name)
{
    tu_begin();
    fn();
    tu_end(name);
}
#define RUN(fn) tu_run(fn, #fn)

static inline int tu_summary(void)
{
    printf("%d passed, %d failed\n", tu_counters()[0], tu_counters()[1]);
    return tu_counters()[1] ? 1 : 0;
}

/* Deterministic PRNG (splitmix64): same numbers on every host. */
static inline uint64_t *tu_rng_state(void)
{
    static uint64_t s = 0x9E3779B97F4A7C15u;
    return &s;
}
static inline void tu_seed(uint64_t seed) { *tu_rng_state() = seed; }
static inline uint64_t tu_rand_u64(void)
{
    uint64_t z = (*tu_rng_state() += 0x9E3779B97F4A7C15u);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9u;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBu;
    return z ^ (z >> 31);
}
/* uniform in [0, 1) with 53 random bits */
static inline double tu_rand01(void) { return (double)(tu_rand_u64() >> 11) * 0x1.0p-53; }
static inline double tu_uniform(double lo, double hi) { return lo + (hi - lo) * tu_rand01(); }
/* uniform integer in [lo, hi] */
static inline int tu_rand_int(int lo, int hi)
{
    return lo + (int)(tu_rand_u64() % (uint64_t)(hi - lo + 1));
}

#endif /* PYFC_TEST_UTIL_H */
