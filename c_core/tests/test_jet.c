/* test_jet.c - checks of the truncated Taylor jets (src/fc_jet.c).
 *
 * Build (from c_core):
 *   cc -std=c99 -Wall -Wextra -Wpedantic -Wconversion -Wdouble-promotion -Werror \
 *      -Iinclude -Isrc tests/test_jet.c src/fc_jet.c -lm -o /tmp/test_jet && /tmp/test_jet
 * Add -DFC_REAL_FLOAT for the float build (looser tolerances; the references
 * are always computed in double). The last line printed is "N passed, M failed";
 * the exit status is nonzero on any failure. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "fc_jet.h"
#include "fc_math.h"

#ifdef FC_REAL_FLOAT
#define TOL_EXACT 2e-5 /* same arithmetic, different rounding */
#define TOL_FD 1e-5 /* float jets vs double finite differences (z0 rounded to float) */
#else
#define TOL_EXACT 1e-12
#define TOL_FD 1e-7 /* observed worst 2.4e-9 */
#endif

#define MAXV 9
#define MAXN 220 /* fc_jet_size(9, 3) */

static int n_pass, n_fail;

static void check(int ok, const char *what, int V, int d, int idx, double got, double want)
{
    if (ok) {
        n_pass++;
        return;
    }
    n_fail++;
    if (n_fail <= 40)
        printf("FAIL %s (V=%d d=%d idx=%d): got %.17g want %.17g\n", what, V, d, idx, got, want);
}

static int close_to(double got, double want, double tol)
{
    const double scale = fabs(want) > 1.0 ? fabs(want) : 1.0;
    return fabs(got - want) <= tol * scale;
}

/* ------------------------------------------------ layout helpers (test side) */

/* exponent vector of every layout index, built by walking the documented order */
static int g_expo[MAXN][MAXV];
static int g_deg[MAXN];

static void build_expo(int V, int d)
{
    int p = 0;
    memset(g_expo, 0, sizeof g_expo);
    g_deg[p++] = 0;
    if (d >= 1)
        for (int i = 0; i < V; i++, p++) {
            g_expo[p][i]++;
            g_deg[p] = 1;
        }
    if (d >= 2)
        for (int i = 0; i < V; i++)
            for (int j = i; j < V; j++, p++) {
                g_expo[p][i]++;
                g_expo[p][j]++;
                g_deg[p] = 2;
            }
    if (d >= 3)
        for (int i = 0; i < V; i++)
            for (int j = i; j < V; j++)
                for (int k = j; k < V; k++, p++) {
                    g_expo[p][i]++;
                    g_expo[p][j]++;
                    g_expo[p][k]++;
                    g_deg[p] = 3;
                }
}

/* index of an exponent vector through the library's index functions */
static int index_of(int V, const int *e)
{
    int v[3], n = 0;
    for (int i = 0; i < V; i++)
        for (int c = 0; c < e[i]; c++) {
            if (n == 3)
                return -1;
            v[n++] = i;
        }
    switch (n) {
    case 0: return 0;
    case 1: return fc_jet_index1(V, v[0]);
    case 2: return fc_jet_index2(V, v[1], v[0]);
    default: return fc_jet_index3(V, v[2], v[0], v[1]);
    }
}

static long binom(int n, int k)
{
    long r = 1;
    for (int i = 1; i <= k; i++)
        r = r * (n - k + i) / i;
    return r;
}

static void test_layout(void)
{
    static int seen[20000];
    for (int V = 1; V <= 12; V++)
        for (int d = 0; d <= 3; d++) {
            const int n = fc_jet_size(V, d);
            check(n == (int)binom(V + d, d), "size == C(V+d,d)", V, d, n, n, (double)binom(V + d, d));
            memset(seen, 0, sizeof seen);
            int p = 0, ok_order = 1, ok_range = 1, ok_sym = 1;
            seen[0]++;
            p = 1;
            if (d >= 1)
                for (int i = 0; i < V; i++, p++) {
                    const int q = fc_jet_index1(V, i);
                    ok_order &= q == p;
                    ok_range &= q >= 0 && q < n;
                    if (q >= 0 && q < n)
                        seen[q]++;
                }
            if (d >= 2)
                for (int i = 0; i < V; i++)
                    for (int j = i; j < V; j++, p++) {
                        const int q = fc_jet_index2(V, i, j);
                        ok_order &= q == p;
                        ok_sym &= fc_jet_index2(V, j, i) == q;
                        ok_range &= q >= 0 && q < n;
                        if (q >= 0 && q < n)
                            seen[q]++;
                    }
            if (d >= 3)
                for (int i = 0; i < V; i++)
                    for (int j = i; j < V; j++)
                        for (int k = j; k < V; k++, p++) {
                            const int q = fc_jet_index3(V, i, j, k);
                            ok_order &= q == p;
                            ok_sym &= fc_jet_index3(V, i, k, j) == q && fc_jet_index3(V, j, i, k) == q &&
                                      fc_jet_index3(V, j, k, i) == q && fc_jet_index3(V, k, i, j) == q &&
                                      fc_jet_index3(V, k, j, i) == q;
                            ok_range &= q >= 0 && q < n;
                            if (q >= 0 && q < n)
                                seen[q]++;
                        }
            int ok_bij = p == n;
            for (int q = 0; q < n; q++)
                ok_bij &= seen[q] == 1;
            check(ok_order, "index order = lexicographic layout", V, d, -1, 0, 0);
            check(ok_range, "index in 0..size-1", V, d, -1, 0, 0);
            check(ok_sym, "index symmetric in its arguments", V, d, -1, 0, 0);
            check(ok_bij, "index bijective onto 0..size-1", V, d, -1, 0, 0);
        }
    /* larger V: closed forms against the walk, last index = size - 1 */
    {
        const int V = 1600;
        check(fc_jet_size(V, 3) == (int)binom(V + 3, 3), "size V=1600", V, 3, 0, fc_jet_size(V, 3), 0);
        check(fc_jet_index3(V, V - 1, V - 1, V - 1) == fc_jet_size(V, 3) - 1, "last index V=1600", V, 3, 0, 0, 0);
        check(fc_jet_index2(V, V - 1, V - 1) == fc_jet_size(V, 2) - 1, "last index2 V=1600", V, 2, 0, 0, 0);
    }
    check(fc_jet_size(0, 1) == 0 && fc_jet_size(3, 4) == 0 && fc_jet_size(3, -1) == 0, "size of bad args", 0, 0, 0, 0,
          0);
}

/* ------------------------------------------------------ random jets, naive ops */

static unsigned long g_rng = 12345u;
static double urand(void) /* in [-1, 1) */
{
    g_rng = (g_rng * 1103515245u + 12345u) & 0x7fffffffu;
    return (double)g_rng / 1073741824.0 - 1.0;
}

static void rand_jet(fc_real *a, int V, int d)
{
    const int n = fc_jet_size(V, d);
    for (int p = 0; p < n; p++)
        a[p] = (fc_real)urand();
}

/* naive truncated product over exponent vectors, in double */
static void naive_mul(double *out, const double *a, const double *b, int V, int d)
{
    const int n = fc_jet_size(V, d);
    for (int p = 0; p < n; p++)
        out[p] = 0.0;
    for (int p = 0; p < n; p++)
        for (int q = 0; q < n; q++) {
            if (g_deg[p] + g_deg[q] > d)
                continue;
            int e[MAXV];
            for (int v = 0; v < V; v++)
                e[v] = g_expo[p][v] + g_expo[q][v];
            out[index_of(V, e)] += a[p] * b[q];
        }
}

static void to_double(double *o, const fc_real *a, int n)
{
    for (int p = 0; p < n; p++)
        o[p] = (double)a[p];
}

/* one check that got[p] is close to want[p] for every p < n, reporting the
 * last coefficient that is not */
static void check_close(const char *what, int V, int d, const double *got, const double *want, int n, double tol)
{
    int bad = -1;
    for (int p = 0; p < n; p++)
        if (!close_to(got[p], want[p], tol))
            bad = p;
    check(bad < 0, what, V, d, bad, bad >= 0 ? got[bad] : 0, bad >= 0 ? want[bad] : 0);
}

static void test_products(void)
{
    fc_real a[MAXN], b[MAXN], o[MAXN], t[MAXN];
    double ad[MAXN], bd[MAXN], ref[MAXN], u[MAXN], up[MAXN], tmp[MAXN];
    for (int V = 1; V <= MAXV; V++)
        for (int d = 0; d <= 3; d++) {
            const int n = fc_jet_size(V, d);
            build_expo(V, d);
            for (int rep = 0; rep < 3; rep++) {
                rand_jet(a, V, d);
                rand_jet(b, V, d);
                b[0] = (fc_real)(2.0 + urand()); /* keep b0 away from 0 for div */
                to_double(ad, a, n);
                to_double(bd, b, n);

                /* mul vs naive */
                double od[MAXN];
                fc_jet_mul(o, a, b, V, d);
                naive_mul(ref, ad, bd, V, d);
                to_double(od, o, n);
                check_close("mul vs naive product", V, d, od, ref, n, TOL_EXACT * 10);

                /* div: (a/b) b == a */
                fc_jet_div(o, a, b, V, d);
                to_double(od, o, n);
                naive_mul(ref, od, bd, V, d);
                check_close("div: (a/b)*b == a", V, d, ref, ad, n, TOL_EXACT * 100);

                /* compose vs naive sum_k dk[k]/k! u^k */
                const fc_real dk[4] = {(fc_real)urand(), (fc_real)urand(), (fc_real)urand(), (fc_real)urand()};
                fc_jet_compose(o, a, dk, V, d);
                for (int p = 0; p < n; p++)
                    u[p] = ad[p];
                u[0] = 0.0;
                for (int p = 0; p < n; p++)
                    ref[p] = 0.0;
                ref[0] = (double)dk[0];
                for (int p = 0; p < n; p++)
                    up[p] = u[p];
                const double fact[4] = {1.0, 1.0, 2.0, 6.0};
                for (int k = 1; k <= d; k++) {
                    for (int p = 0; p < n; p++)
                        ref[p] += (double)dk[k] / fact[k] * up[p];
                    naive_mul(tmp, up, u, V, d);
                    memcpy(up, tmp, sizeof(double) * (size_t)n);
                }
                to_double(od, o, n);
                check_close("compose vs naive Horner", V, d, od, ref, n, TOL_EXACT * 10);

                /* aliasing: in-place results are bit-identical to out-of-place */
                fc_jet_mul(o, a, b, V, d);
                fc_jet_copy(t, a, V, d);
                fc_jet_mul(t, t, b, V, d);
                check(memcmp(t, o, sizeof(fc_real) * (size_t)n) == 0, "mul out == a", V, d, -1, 0, 0);
                fc_jet_copy(t, b, V, d);
                fc_jet_mul(t, a, t, V, d);
                check(memcmp(t, o, sizeof(fc_real) * (size_t)n) == 0, "mul out == b", V, d, -1, 0, 0);
                fc_jet_mul(o, a, a, V, d);
                fc_jet_copy(t, a, V, d);
                fc_jet_mul(t, t, t, V, d);
                check(memcmp(t, o, sizeof(fc_real) * (size_t)n) == 0, "mul out == a == b", V, d, -1, 0, 0);
                fc_jet_square(t, a, V, d);
                int ok = 1;
                for (int p = 0; p < n; p++)
                    ok &= close_to((double)t[p], (double)o[p], TOL_EXACT * 10);
                check(ok, "square == mul(a, a)", V, d, -1, 0, 0);
                fc_jet_copy(t, a, V, d);
                fc_jet_square(t, t, V, d);
                fc_jet_square(o, a, V, d);
                check(memcmp(t, o, sizeof(fc_real) * (size_t)n) == 0, "square out == a", V, d, -1, 0, 0);
                fc_jet_div(o, a, b, V, d);
                fc_jet_copy(t, a, V, d);
                fc_jet_div(t, t, b, V, d);
                check(memcmp(t, o, sizeof(fc_real) * (size_t)n) == 0, "div out == a", V, d, -1, 0, 0);
                fc_jet_compose(o, a, dk, V, d);
                fc_jet_copy(t, a, V, d);
                fc_jet_compose(t, t, dk, V, d);
                check(memcmp(t, o, sizeof(fc_real) * (size_t)n) == 0, "compose out == a", V, d, -1, 0, 0);

                /* recip: a * (1/a) == 1 */
                fc_jet_recip(o, b, V, d);
                fc_jet_mul(t, o, b, V, d);
                ok = close_to((double)t[0], 1.0, TOL_EXACT * 10);
                for (int p = 1; p < n; p++)
                    ok &= close_to((double)t[p], 0.0, TOL_EXACT * 100);
                check(ok, "recip(b) * b == 1", V, d, -1, 0, 0);

                /* powi vs repeated mul, including a0 = 0 and p = 0 */
                fc_jet_copy(t, a, V, d);
                if (rep == 0)
                    t[0] = FC_R(0);
                for (int pw = 0; pw <= 5; pw++) {
                    fc_real r[MAXN], s[MAXN];
                    fc_jet_const(r, FC_R(1), V, d);
                    for (int c = 0; c < pw; c++) {
                        fc_jet_mul(s, r, t, V, d);
                        fc_jet_copy(r, s, V, d);
                    }
                    fc_jet_powi(s, t, pw, V, d);
                    ok = 1;
                    for (int p = 0; p < n; p++)
                        ok &= close_to((double)s[p], (double)r[p], TOL_EXACT * 100);
                    check(ok, rep == 0 ? "powi vs repeated mul (a0 = 0)" : "powi vs repeated mul", V, d, pw, 0, 0);
                }
                /* negative powers: powi(b, -2) * b^2 == 1 */
                {
                    fc_real r[MAXN], s[MAXN];
                    fc_jet_powi(r, b, -2, V, d);
                    fc_jet_square(s, b, V, d);
                    fc_jet_mul(r, r, s, V, d);
                    ok = close_to((double)r[0], 1.0, TOL_EXACT * 10);
                    for (int p = 1; p < n; p++)
                        ok &= close_to((double)r[p], 0.0, TOL_EXACT * 100);
                    check(ok, "powi(b, -2) * b^2 == 1", V, d, -1, 0, 0);
                }
            }
        }
}

/* ------------------------------------------------------ linear ops, smoke */

static void test_linear(void)
{
    const int V = 4, d = 3, n = fc_jet_size(V, d);
    fc_real a[MAXN], b[MAXN], o[MAXN];
    rand_jet(a, V, d);
    rand_jet(b, V, d);
    int ok = 1;
    fc_jet_add(o, a, b, V, d);
    for (int p = 0; p < n; p++)
        ok &= o[p] == a[p] + b[p];
    fc_jet_sub(o, a, b, V, d);
    for (int p = 0; p < n; p++)
        ok &= o[p] == a[p] - b[p];
    fc_jet_scale(o, a, FC_R(3), V, d);
    for (int p = 0; p < n; p++)
        ok &= o[p] == FC_R(3) * a[p];
    fc_jet_copy(o, b, V, d);
    fc_jet_axpy(o, FC_R(-2), a, V, d);
    for (int p = 0; p < n; p++)
        ok &= o[p] == b[p] + FC_R(-2) * a[p];
    fc_jet_add_const(o, a, FC_R(5), V, d);
    ok &= o[0] == a[0] + FC_R(5);
    for (int p = 1; p < n; p++)
        ok &= o[p] == a[p];
    fc_jet_copy(o, a, V, d);
    fc_jet_scale(o, o, FC_R(2), V, d);
    fc_jet_add(o, o, o, V, d);
    fc_jet_axpy(o, FC_R(-4), o, V, d);
    for (int p = 0; p < n; p++)
        ok &= o[p] == FC_R(-3) * (FC_R(4) * a[p]);
    fc_jet_var(o, FC_R(0.5), 2, V, d);
    for (int p = 0; p < n; p++)
        ok &= o[p] == (p == 0 ? FC_R(0.5) : p == fc_jet_index1(V, 2) ? FC_R(1) : FC_R(0));
    fc_jet_const(o, FC_R(7), V, d);
    for (int p = 0; p < n; p++)
        ok &= o[p] == (p == 0 ? FC_R(7) : FC_R(0));
    check(ok, "linear ops", V, d, -1, 0, 0);

    /* bad arguments leave the output alone */
    fc_real sentinel[4] = {FC_R(9), FC_R(9), FC_R(9), FC_R(9)};
    fc_jet_mul(sentinel, a, b, 0, 1);
    fc_jet_compose(sentinel, a, a, 1, 4);
    fc_jet_partial(sentinel, a, 0, 1, 0);
    check(sentinel[0] == FC_R(9) && sentinel[1] == FC_R(9), "bad V or d is a no-op", 0, 0, -1, 0, 0);
}

/* ------------------------------------------- analytic functions vs finite diff */

typedef double (*scalar_fn)(const double *z);
typedef void (*jet_fn)(fc_real *out, const fc_real *z0, int V, int d);

/* work jets of the builders */
static fc_real J[12][MAXN];

/* T1: f = exp(x y) sqrt(1 + z^2) / (2 + tanh x) */
static double f1(const double *z)
{
    return exp(z[0] * z[1]) * sqrt(1.0 + z[2] * z[2]) / (2.0 + tanh(z[0]));
}
static void j1(fc_real *out, const fc_real *z0, int V, int d)
{
    fc_real *x = J[0], *y = J[1], *z = J[2], *t = J[3], *u = J[4], *w = J[5];
    fc_jet_var(x, z0[0], 0, V, d);
    fc_jet_var(y, z0[1], 1, V, d);
    fc_jet_var(z, z0[2], 2, V, d);
    fc_jet_mul(t, x, y, V, d);
    fc_jet_exp(t, t, V, d);        /* e^{xy} */
    fc_jet_square(u, z, V, d);
    fc_jet_add_const(u, u, FC_R(1), V, d);
    fc_jet_sqrt(u, u, V, d);       /* sqrt(1 + z^2) */
    fc_jet_mul(t, t, u, V, d);
    fc_jet_tanh(w, x, V, d);
    fc_jet_add_const(w, w, FC_R(2), V, d);
    fc_jet_div(out, t, w, V, d);
}

/* T2 (V = 4, x0 = 0): f = tanh(x + 2y - z w) x^3 + 1/(1 + x^2 + y^2) + (y z)^2 + w^-2 */
static double f2(const double *z)
{
    const double x = z[0], y = z[1], zz = z[2], w = z[3];
    return tanh(x + 2.0 * y - zz * w) * x * x * x + 1.0 / (1.0 + x * x + y * y) + (y * zz) * (y * zz) +
           1.0 / (w * w);
}
static void j2(fc_real *out, const fc_real *z0, int V, int d)
{
    fc_real *x = J[0], *y = J[1], *z = J[2], *w = J[3], *t = J[4], *u = J[5], *s = J[6];
    fc_jet_var(x, z0[0], 0, V, d);
    fc_jet_var(y, z0[1], 1, V, d);
    fc_jet_var(z, z0[2], 2, V, d);
    fc_jet_var(w, z0[3], 3, V, d);
    fc_jet_mul(t, z, w, V, d);
    fc_jet_scale(t, t, FC_R(-1), V, d);
    fc_jet_axpy(t, FC_R(2), y, V, d);
    fc_jet_add(t, t, x, V, d);
    fc_jet_tanh(t, t, V, d);
    fc_jet_powi(u, x, 3, V, d);
    fc_jet_mul(out, t, u, V, d);
    fc_jet_square(u, x, V, d);
    fc_jet_square(s, y, V, d);
    fc_jet_add(u, u, s, V, d);
    fc_jet_add_const(u, u, FC_R(1), V, d);
    fc_jet_recip(u, u, V, d);
    fc_jet_add(out, out, u, V, d);
    fc_jet_mul(u, y, z, V, d);
    fc_jet_powi(u, u, 2, V, d);
    fc_jet_add(out, out, u, V, d);
    fc_jet_powi(u, w, -2, V, d);
    fc_jet_add(out, out, u, V, d);
}

/* T3 (V = 2): f = sqrt(e^x + y^2) tanh(x y) / (x + 3) + (x - y)^2 */
static double f3(const double *z)
{
    const double x = z[0], y = z[1];
    return sqrt(exp(x) + y * y) * tanh(x * y) / (x + 3.0) + (x - y) * (x - y);
}
static void j3(fc_real *out, const fc_real *z0, int V, int d)
{
    fc_real *x = J[0], *y = J[1], *t = J[2], *u = J[3], *s = J[4];
    fc_jet_var(x, z0[0], 0, V, d);
    fc_jet_var(y, z0[1], 1, V, d);
    fc_jet_exp(t, x, V, d);
    fc_jet_square(u, y, V, d);
    fc_jet_add(t, t, u, V, d);
    fc_jet_sqrt(t, t, V, d);
    fc_jet_mul(u, x, y, V, d);
    fc_jet_tanh(u, u, V, d);
    fc_jet_mul(t, t, u, V, d);
    fc_jet_add_const(u, x, FC_R(3), V, d);
    fc_jet_div(out, t, u, V, d);
    fc_jet_sub(s, x, y, V, d);
    fc_jet_square(s, s, V, d);
    fc_jet_add(out, out, s, V, d);
}

/* T4 (V = 1): f = exp(tanh x) / sqrt(x) + sin(x^2)   (sin through compose) */
static double f4(const double *z)
{
    const double x = z[0];
    return exp(tanh(x)) / sqrt(x) + sin(x * x);
}
static void j4(fc_real *out, const fc_real *z0, int V, int d)
{
    fc_real *x = J[0], *t = J[1], *u = J[2];
    fc_jet_var(x, z0[0], 0, V, d);
    fc_jet_tanh(t, x, V, d);
    fc_jet_exp(t, t, V, d);
    fc_jet_sqrt(u, x, V, d);
    fc_jet_div(out, t, u, V, d);
    fc_jet_square(u, x, V, d);
    const double s = sin((double)u[0]), c = cos((double)u[0]);
    const fc_real dk[4] = {(fc_real)s, (fc_real)c, (fc_real)-s, (fc_real)-c};
    fc_jet_compose(u, u, dk, V, d);
    fc_jet_add(out, out, u, V, d);
}

/* T5 (V = 5): f = exp(0.3 (z0 + z1 z2)) tanh(z3 - z4 z0) + z1 z2 z3 + sqrt(2 + z4) / (1 + z0^2) */
static double f5(const double *z)
{
    return exp(0.3 * (z[0] + z[1] * z[2])) * tanh(z[3] - z[4] * z[0]) + z[1] * z[2] * z[3] +
           sqrt(2.0 + z[4]) / (1.0 + z[0] * z[0]);
}
static void j5(fc_real *out, const fc_real *z0, int V, int d)
{
    fc_real *v[5] = {J[0], J[1], J[2], J[3], J[4]};
    fc_real *t = J[5], *u = J[6], *s = J[7];
    for (int i = 0; i < 5; i++)
        fc_jet_var(v[i], z0[i], i, V, d);
    fc_jet_mul(t, v[1], v[2], V, d);
    fc_jet_add(t, t, v[0], V, d);
    fc_jet_scale(t, t, FC_R(0.3), V, d);
    fc_jet_exp(t, t, V, d);
    fc_jet_mul(u, v[4], v[0], V, d);
    fc_jet_sub(u, v[3], u, V, d);
    fc_jet_tanh(u, u, V, d);
    fc_jet_mul(out, t, u, V, d);
    fc_jet_mul(t, v[1], v[2], V, d);
    fc_jet_mul(t, t, v[3], V, d);
    fc_jet_add(out, out, t, V, d);
    fc_jet_add_const(t, v[4], FC_R(2), V, d);
    fc_jet_sqrt(t, t, V, d);
    fc_jet_square(u, v[0], V, d);
    fc_jet_add_const(u, u, FC_R(1), V, d);
    fc_jet_div(s, t, u, V, d);
    fc_jet_add(out, out, s, V, d);
}

/* central-difference stencils for derivative orders 1..3 (offsets in units of h) */
static const int st_n[4] = {1, 2, 3, 4};
static const int st_off[4][4] = {{0}, {-1, 1}, {-1, 0, 1}, {-2, -1, 1, 2}};
static const double st_w[4][4] = {{1.0}, {-0.5, 0.5}, {1.0, -2.0, 1.0}, {-0.5, 1.0, -1.0, 0.5}};

/* D^e f (z0) by the tensor-product stencil with step h */
static double fd_rec(scalar_fn f, double *z, const int *e, int V, int v, double h)
{
    if (v == V)
        return f(z);
    if (e[v] == 0)
        return fd_rec(f, z, e, V, v + 1, h);
    const int o = e[v];
    const double zv = z[v];
    double s = 0.0;
    for (int m = 0; m < st_n[o]; m++) {
        z[v] = zv + st_off[o][m] * h;
        s += st_w[o][m] * fd_rec(f, z, e, V, v + 1, h);
    }
    z[v] = zv;
    return s / pow(h, o);
}

/* Taylor coefficient D^e f / e! with two Richardson steps (error O(h^6)) */
static double fd_coef(scalar_fn f, const double *z0, const int *e, int V)
{
    double z[MAXV], fact = 1.0;
    int deg = 0;
    for (int v = 0; v < V; v++) {
        z[v] = z0[v];
        deg += e[v];
        for (int c = 2; c <= e[v]; c++)
            fact *= c;
    }
    if (deg == 0)
        return f(z);
    const double h = 2e-2;
    const double d1 = fd_rec(f, z, e, V, 0, h);
    const double d2 = fd_rec(f, z, e, V, 0, h / 2);
    const double d3 = fd_rec(f, z, e, V, 0, h / 4);
    const double r1 = (4.0 * d2 - d1) / 3.0, r2 = (4.0 * d3 - d2) / 3.0;
    return (16.0 * r2 - r1) / 15.0 / fact;
}

static void test_function(const char *name, scalar_fn f, jet_fn jf, int V, const double *z0d)
{
    fc_real z0[MAXV], out[4][MAXN];
    for (int v = 0; v < V; v++)
        z0[v] = (fc_real)z0d[v];
    for (int d = 0; d <= 3; d++)
        jf(out[d], z0, V, d);
    build_expo(V, 3);
    const int n = fc_jet_size(V, 3);
    double worst = 0.0;
    int ok = 1, bad = -1;
    double got = 0, want = 0;
    for (int p = 0; p < n; p++) {
        const double ref = fd_coef(f, z0d, g_expo[p], V);
        const double err = fabs((double)out[3][p] - ref) / (fabs(ref) > 1.0 ? fabs(ref) : 1.0);
        if (err > worst)
            worst = err;
        if (!close_to((double)out[3][p], ref, TOL_FD)) {
            ok = 0;
            bad = p;
            got = (double)out[3][p];
            want = ref;
        }
    }
    char what[200];
    snprintf(what, sizeof what, "%s: all coefficients vs finite differences (worst %.1e)", name, worst);
    check(ok, what, V, 3, bad, got, want);
    /* truncation: the degree-e evaluation is the prefix of the degree-3 one */
    for (int d = 0; d < 3; d++) {
        const int m = fc_jet_size(V, d);
        snprintf(what, sizeof what, "%s: degree-%d jet is the prefix of the degree-3 jet", name, d);
        check(memcmp(out[d], out[3], sizeof(fc_real) * (size_t)m) == 0, what, V, d, -1, 0, 0);
    }
}

/* ------------------------------------------------------------- partial */

/* gradient of T1 built analytically as degree-2 jets:
 *   f_x = y E S / D - E S (1 - t^2) / D^2,  f_y = x E S / D,  f_z = E (z / S) / D
 * with E = e^{xy}, S = sqrt(1 + z^2), t = tanh x, D = 2 + t. */
static void j1_grad(fc_real *g[3], const fc_real *z0, int V, int d)
{
    fc_real *x = J[0], *y = J[1], *z = J[2], *E = J[3], *S = J[4], *t = J[5], *D = J[6], *q = J[7], *r = J[8],
            *s = J[9];
    fc_jet_var(x, z0[0], 0, V, d);
    fc_jet_var(y, z0[1], 1, V, d);
    fc_jet_var(z, z0[2], 2, V, d);
    fc_jet_mul(E, x, y, V, d);
    fc_jet_exp(E, E, V, d);
    fc_jet_square(S, z, V, d);
    fc_jet_add_const(S, S, FC_R(1), V, d);
    fc_jet_sqrt(S, S, V, d);
    fc_jet_tanh(t, x, V, d);
    fc_jet_add_const(D, t, FC_R(2), V, d);
    fc_jet_mul(q, E, S, V, d);
    fc_jet_div(q, q, D, V, d); /* q = E S / D */
    fc_jet_mul(g[0], y, q, V, d);
    fc_jet_square(r, t, V, d);
    fc_jet_scale(r, r, FC_R(-1), V, d);
    fc_jet_add_const(r, r, FC_R(1), V, d); /* 1 - t^2 */
    fc_jet_mul(r, r, q, V, d);
    fc_jet_div(r, r, D, V, d);
    fc_jet_sub(g[0], g[0], r, V, d);
    fc_jet_mul(g[1], x, q, V, d);
    fc_jet_div(s, z, S, V, d);
    fc_jet_mul(s, s, E, V, d);
    fc_jet_div(g[2], s, D, V, d);
}

static void test_partial(void)
{
    const int V = 3;
    const double z0d[3] = {0.3, -0.7, 0.5};
    fc_real z0[3], f[4][MAXN], gbuf[3][MAXN], pd[MAXN];
    fc_real *g[3] = {gbuf[0], gbuf[1], gbuf[2]};
    for (int v = 0; v < V; v++)
        z0[v] = (fc_real)z0d[v];
    for (int d = 1; d <= 3; d++) {
        j1(f[d], z0, V, d);
        j1_grad(g, z0, V, d - 1);
        for (int v = 0; v < V; v++) {
            fc_jet_partial(pd, f[d], v, V, d);
            const int n = fc_jet_size(V, d - 1);
            double got[MAXN], want[MAXN];
            to_double(got, pd, n);
            to_double(want, g[v], n);
            check_close("partial vs analytic derivative jet", V, d, got, want, n, TOL_EXACT * 100);
        }
    }
    /* partial of a random jet vs the monomial rule on exponent vectors, V = 1..6 */
    for (int Vr = 1; Vr <= 6; Vr++)
        for (int d = 1; d <= 3; d++) {
            fc_real a[MAXN], o[MAXN];
            rand_jet(a, Vr, d);
            build_expo(Vr, d);
            for (int v = 0; v < Vr; v++) {
                fc_jet_partial(o, a, v, Vr, d);
                int ok = 1;
                const int n = fc_jet_size(Vr, d - 1);
                for (int p = 0; p < n; p++) {
                    int e[MAXV];
                    memcpy(e, g_expo[p], sizeof e);
                    const int mult = e[v] + 1;
                    e[v]++;
                    ok &= o[p] == (fc_real)mult * a[index_of(Vr, e)];
                }
                check(ok, "partial vs monomial rule", Vr, d, v, 0, 0);
            }
        }
    /* derivative readers on T1: D^a f = a! c_a */
    const int n3 = fc_jet_size(V, 3);
    (void)n3;
    check(fc_jet_deriv1(f[3], V, 2) == f[3][3], "deriv1", V, 3, -1, 0, 0);
    check(fc_jet_deriv2(f[3], V, 1, 1) == FC_R(2) * f[3][fc_jet_index2(V, 1, 1)] &&
              fc_jet_deriv2(f[3], V, 2, 0) == f[3][fc_jet_index2(V, 0, 2)],
          "deriv2", V, 3, -1, 0, 0);
    check(fc_jet_deriv3(f[3], V, 0, 0, 0) == FC_R(6) * f[3][fc_jet_index3(V, 0, 0, 0)] &&
              fc_jet_deriv3(f[3], V, 1, 0, 1) == FC_R(2) * f[3][fc_jet_index3(V, 0, 1, 1)] &&
              fc_jet_deriv3(f[3], V, 2, 0, 1) == f[3][fc_jet_index3(V, 0, 1, 2)],
          "deriv3", V, 3, -1, 0, 0);
    /* d^3 f / dx dy dz from the jet vs finite differences */
    {
        const int e[3] = {1, 1, 1};
        const double ref = fd_coef(f1, z0d, e, 3);
        const double got = (double)fc_jet_deriv3(f[3], V, 0, 1, 2);
        check(close_to(got, ref, TOL_FD), "deriv3(x,y,z) vs finite differences", V, 3, -1, got, ref);
    }
}

int main(void)
{
    test_layout();
    test_linear();
    test_products();
    {
        const double z1[3] = {0.3, -0.7, 0.5};
        test_function("T1 exp(xy)sqrt(1+z^2)/(2+tanh x)", f1, j1, 3, z1);
        const double z2[4] = {0.0, 0.2, -0.4, 0.9};
        test_function("T2 tanh(.)x^3 + 1/(1+x^2+y^2) + (yz)^2 + w^-2 at x=0", f2, j2, 4, z2);
        const double z3[2] = {0.4, -1.1};
        test_function("T3 sqrt(e^x+y^2)tanh(xy)/(x+3) + (x-y)^2", f3, j3, 2, z3);
        const double z4[1] = {0.8};
        test_function("T4 exp(tanh x)/sqrt x + sin(x^2)", f4, j4, 1, z4);
        const double z5[5] = {0.2, -0.5, 0.7, 0.1, 0.3};
        test_function("T5 five variables", f5, j5, 5, z5);
    }
    test_partial();
    printf("%d passed, %d failed\n", n_pass, n_fail);
    return n_fail != 0;
}
