/* fc_jet.h - truncated multivariate Taylor polynomials ("jets") of degree <= 3
 * (private to the core).
 *
 * A jet of degree d in V variables (V >= 1, 0 <= d <= FC_JET_MAX_DEGREE)
 * represents f(z0 + h) = sum_{|a| <= d} c_a h^a with MONOMIAL coefficients
 * c_a = (D^a f)(z0) / a!, truncated at degree d. It is a caller-owned array
 * of fc_jet_size(V, d) = C(V + d, d) fc_real, laid out degree-graded:
 *
 *   [ c0 | c_i, i = 0..V-1 | c_ij, i <= j | c_ijk, i <= j <= k ]
 *
 * with each block in lexicographic order (first index outermost). Truncating
 * a jet to a lower degree is taking a prefix of the array, and every
 * operation computes the degree-e prefix of its result exactly as it would
 * at degree e (bit for bit), so prefixes of results are results of prefixes.
 *
 * Conventions of every operation below:
 *   - V and d are the last two arguments; all jets passed to one call have
 *     that V and degree d (fc_jet_partial: input d, output d - 1).
 *   - Calls with V < 1 or d outside 0..FC_JET_MAX_DEGREE do nothing.
 *   - Nothing allocates; there are no work buffers.
 *   - Aliasing: "out may be a" means out == a exactly (same array); partial
 *     overlaps of distinct jets are never allowed. Where nothing is said,
 *     out must not overlap any input.
 *   - V is bounded only by int range: fc_jet_size(V, 3) needs
 *     V (V+1) (V+2) / 2 < INT_MAX, i.e. V <= 1600.
 * Nothing checks for finiteness; domain preconditions (a0 > 0 for sqrt,
 * b0 != 0 for div, ...) are the caller's. */
#ifndef PYFC_FC_JET_H
#define PYFC_FC_JET_H

#include "pyfc/fc_config.h"

#define FC_JET_MAX_DEGREE 3

#if FC_MAX_ORDER - 1 > FC_JET_MAX_DEGREE
#error "FC_MAX_ORDER - 1 exceeds FC_JET_MAX_DEGREE: the jets stop at degree 3"
#endif

/* ---- layout: sizes and indices (closed forms, no tables) ---- */

/* Number of coefficients C(V + d, d) of a degree-d jet; 0 when V < 1 or d
 * is outside 0..FC_JET_MAX_DEGREE. */
static inline int fc_jet_size(int V, int d)
{
    if (V < 1 || d < 0 || d > FC_JET_MAX_DEGREE)
        return 0;
    int n = 1;
    if (d >= 1)
        n += V;
    if (d >= 2)
        n += V * (V + 1) / 2;
    if (d >= 3)
        n += (V * (V + 1) / 2) * (V + 2) / 3;
    return n;
}

/* Index of c_i (the coefficient of h_i), 0 <= i < V. */
static inline int fc_jet_index1(int V, int i)
{
    (void)V;
    return 1 + i;
}

/* Index of c_ij (the coefficient of h_i h_j), 0 <= i, j < V in either order. */
static inline int fc_jet_index2(int V, int i, int j)
{
    if (i > j) {
        int t = i;
        i = j;
        j = t;
    }
    /* row i starts after the sum_{r < i} (V - r) pairs of the earlier rows */
    return 1 + V + i * (2 * V - i + 1) / 2 + (j - i);
}

/* Index of c_ijk (the coefficient of h_i h_j h_k), 0 <= i, j, k < V in any order. */
static inline int fc_jet_index3(int V, int i, int j, int k)
{
    int t;
    if (i > j) {
        t = i;
        i = j;
        j = t;
    }
    if (j > k) {
        t = j;
        j = k;
        k = t;
    }
    if (i > j) {
        t = i;
        i = j;
        j = t;
    }
    /* triples with first index < i: C(V+2,3) - C(V-i+2,3);
     * then with first i, second < j: C(V-i+1,2) - C(V-j+1,2); then k - j. */
    const int m = V - i, n = V - j;
    const int off3 = 1 + V + V * (V + 1) / 2;
    const int before_i = (V * (V + 1) / 2) * (V + 2) / 3 - (m * (m + 1) / 2) * (m + 2) / 3;
    const int before_j = m * (m + 1) / 2 - n * (n + 1) / 2;
    return off3 + before_i + before_j + (k - j);
}

/* ---- reading derivatives: D^a f (z0) = a! c_a ---- */

/* d f / d z_i at z0. */
static inline fc_real fc_jet_deriv1(const fc_real *a, int V, int i)
{
    return a[fc_jet_index1(V, i)];
}

/* d^2 f / d z_i d z_j at z0 (needs d >= 2). */
static inline fc_real fc_jet_deriv2(const fc_real *a, int V, int i, int j)
{
    const fc_real c = a[fc_jet_index2(V, i, j)];
    return i == j ? c + c : c;
}

/* d^3 f / d z_i d z_j d z_k at z0 (needs d >= 3). */
static inline fc_real fc_jet_deriv3(const fc_real *a, int V, int i, int j, int k)
{
    const fc_real c = a[fc_jet_index3(V, i, j, k)];
    if (i == j && j == k)
        return (fc_real)6 * c;
    if (i == j || j == k || i == k)
        return c + c;
    return c;
}

/* ---- construction and linear operations ---- */

/* out = 0. */
void fc_jet_zero(fc_real *out, int V, int d);
/* out = the constant c. */
void fc_jet_const(fc_real *out, fc_real c, int V, int d);
/* out = the variable z_var at z0 = value: c0 = value, c_var = 1, rest 0. */
void fc_jet_var(fc_real *out, fc_real value, int var, int V, int d);
/* out = a (out == a is a no-op). */
void fc_jet_copy(fc_real *out, const fc_real *a, int V, int d);
/* out = a + b; out may be a and/or b. */
void fc_jet_add(fc_real *out, const fc_real *a, const fc_real *b, int V, int d);
/* out = a - b; out may be a and/or b. */
void fc_jet_sub(fc_real *out, const fc_real *a, const fc_real *b, int V, int d);
/* out = s a; out may be a. */
void fc_jet_scale(fc_real *out, const fc_real *a, fc_real s, int V, int d);
/* y += s x; y may be x. */
void fc_jet_axpy(fc_real *y, fc_real s, const fc_real *x, int V, int d);
/* out = a + c (constant term only); out may be a. */
void fc_jet_add_const(fc_real *out, const fc_real *a, fc_real c, int V, int d);

/* ---- products ---- */

/* out = a b truncated at degree d; out may be a and/or b. */
void fc_jet_mul(fc_real *out, const fc_real *a, const fc_real *b, int V, int d);
/* out = a / b truncated at degree d; needs b0 != 0; out may be a, NOT b. */
void fc_jet_div(fc_real *out, const fc_real *a, const fc_real *b, int V, int d);

/* ---- composition with scalar functions ---- */

/* out = sum_{k=0}^{d} dk[k] / k! (a - a0)^k, i.e. g(a) for a scalar g with
 * dk[k] = g^(k)(a0) (only dk[0..d] are read); out may be a. */
void fc_jet_compose(fc_real *out, const fc_real *a, const fc_real *dk, int V, int d);
/* out = exp(a); out may be a. */
void fc_jet_exp(fc_real *out, const fc_real *a, int V, int d);
/* out = sqrt(a); needs a0 > 0; out may be a. */
void fc_jet_sqrt(fc_real *out, const fc_real *a, int V, int d);
/* out = tanh(a); out may be a. */
void fc_jet_tanh(fc_real *out, const fc_real *a, int V, int d);
/* out = 1 / a; needs a0 != 0; out may be a. */
void fc_jet_recip(fc_real *out, const fc_real *a, int V, int d);
/* out = a^p for an integer p: exact polynomial for p >= 0 (any a0, a^0 = 1);
 * p < 0 needs a0 != 0. Meant for small |p| (cost grows with |p|). out may be a. */
void fc_jet_powi(fc_real *out, const fc_real *a, int p, int V, int d);
/* out = a^2; out may be a. */
void fc_jet_square(fc_real *out, const fc_real *a, int V, int d);

/* ---- differentiation ---- */

/* out (degree d - 1) = d a / d z_var from a of degree d, 1 <= d <= 3; exact
 * (the derivative of the degree-d truncation is the degree-(d-1) truncation
 * of the derivative). out must not overlap a. */
void fc_jet_partial(fc_real *restrict out, const fc_real *restrict a, int var, int V, int d);

#endif /* PYFC_FC_JET_H */
