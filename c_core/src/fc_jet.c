/* fc_jet.c - truncated multivariate Taylor polynomials of degree <= 3.
 *
 * Block offsets: off1 = 1, off2 = 1 + V, off3 = off2 + V (V+1) / 2.
 * Pair (i, j), i <= j, sits at row2(i) + j with row2(i) = off2 + i (2V - i - 1) / 2;
 * triple (i, j, k), i <= j <= k, at row3(i, j) + k.
 * All block loops walk the output sequentially in the layout order and find
 * the lower-degree coefficients they need through row2().
 *
 * Aliasing: products and compositions build degree e of the result from
 * degrees < e of the inputs plus the input coefficient at the same index,
 * read before it is written. Running the blocks from degree d down to 0
 * therefore lets out be an input (mul, compose); div needs its own
 * lower-degree output, so it runs upwards and lets out be the dividend only. */
#include "fc_jet.h"
#include "fc_math.h"

#define JET_ARGS_OK(V, d) ((V) >= 1 && (d) >= 0 && (d) <= FC_JET_MAX_DEGREE)

static inline int off2_of(int V)
{
    return 1 + V;
}

static inline int off3_of(int V)
{
    return 1 + V + V * (V + 1) / 2;
}

/* index of pair (i, j) is row2(V, i) + j for i <= j */
static inline int row2(int V, int i)
{
    return 1 + V + i * (2 * V - i - 1) / 2;
}

/* index of triple (i, j, k) is row3(V, i, j) + k for i <= j <= k */
static inline int row3(int V, int i, int j)
{
    return fc_jet_index3(V, i, j, j) - j;
}

/* ---------------------------------------------------------------- linear */

void fc_jet_zero(fc_real *out, int V, int d)
{
    const int n = fc_jet_size(V, d);
    for (int p = 0; p < n; p++)
        out[p] = FC_R(0);
}

void fc_jet_const(fc_real *out, fc_real c, int V, int d)
{
    if (!JET_ARGS_OK(V, d))
        return;
    fc_jet_zero(out, V, d);
    out[0] = c;
}

void fc_jet_var(fc_real *out, fc_real value, int var, int V, int d)
{
    if (!JET_ARGS_OK(V, d))
        return;
    fc_jet_zero(out, V, d);
    out[0] = value;
    if (d >= 1)
        out[1 + var] = FC_R(1);
}

void fc_jet_copy(fc_real *out, const fc_real *a, int V, int d)
{
    if (out == a)
        return;
    const int n = fc_jet_size(V, d);
    for (int p = 0; p < n; p++)
        out[p] = a[p];
}

void fc_jet_add(fc_real *out, const fc_real *a, const fc_real *b, int V, int d)
{
    const int n = fc_jet_size(V, d);
    for (int p = 0; p < n; p++)
        out[p] = a[p] + b[p];
}

void fc_jet_sub(fc_real *out, const fc_real *a, const fc_real *b, int V, int d)
{
    const int n = fc_jet_size(V, d);
    for (int p = 0; p < n; p++)
        out[p] = a[p] - b[p];
}

void fc_jet_scale(fc_real *out, const fc_real *a, fc_real s, int V, int d)
{
    const int n = fc_jet_size(V, d);
    for (int p = 0; p < n; p++)
        out[p] = s * a[p];
}

void fc_jet_axpy(fc_real *y, fc_real s, const fc_real *x, int V, int d)
{
    const int n = fc_jet_size(V, d);
    for (int p = 0; p < n; p++)
        y[p] += s * x[p];
}

void fc_jet_add_const(fc_real *out, const fc_real *a, fc_real c, int V, int d)
{
    const int n = fc_jet_size(V, d);
    if (n == 0)
        return;
    out[0] = a[0] + c;
    for (int p = 1; p < n; p++)
        out[p] = a[p];
}

/* -------------------------------------------------------------- products */

/* Degree-e block of a product-like result, e = 1, 2, 3:
 *   o_c = ca a_c + cb b_c + sc sum_{x+y=c, x,y nonconstant} x_x y_y
 * where the cross sum only reads degrees 1..e-1 of x and y. mul uses
 * (x, y) = (a, b); div uses x = o (its own lower degrees). No restrict:
 * o may be a, b (mul) or x (div) as explained at the top. */

static inline void blk1(fc_real *o, const fc_real *a, const fc_real *b, fc_real ca, fc_real cb, int V)
{
    for (int i = 1; i <= V; i++)
        o[i] = ca * a[i] + cb * b[i];
}

static inline void blk2(fc_real *o, const fc_real *a, const fc_real *b, const fc_real *x, const fc_real *y,
                        fc_real ca, fc_real cb, fc_real sc, int V)
{
    const fc_real *x1 = x + 1, *y1 = y + 1;
    int p = off2_of(V);
    for (int i = 0; i < V; i++) {
        const fc_real xi = x1[i], yi = y1[i];
        o[p] = ca * a[p] + cb * b[p] + sc * (xi * yi);
        p++;
        for (int j = i + 1; j < V; j++, p++)
            o[p] = ca * a[p] + cb * b[p] + sc * (xi * y1[j] + x1[j] * yi);
    }
}

static inline void blk3(fc_real *o, const fc_real *a, const fc_real *b, const fc_real *x, const fc_real *y,
                        fc_real ca, fc_real cb, fc_real sc, int V)
{
    const fc_real *x1 = x + 1, *y1 = y + 1;
    int p = off3_of(V);
    for (int i = 0; i < V; i++) {
        const int ri = row2(V, i);
        const fc_real *xi2 = x + ri, *yi2 = y + ri; /* xi2[k] = x_ik, k >= i */
        const fc_real xi = x1[i], yi = y1[i], xii = xi2[i], yii = yi2[i];
        /* (i,i,i): split i | ii */
        o[p] = ca * a[p] + cb * b[p] + sc * (xi * yii + xii * yi);
        p++;
        /* (i,i,k), k > i: splits i | ik and k | ii */
        for (int k = i + 1; k < V; k++, p++)
            o[p] = ca * a[p] + cb * b[p] + sc * (xi * yi2[k] + xi2[k] * yi + x1[k] * yii + xii * y1[k]);
        for (int j = i + 1; j < V; j++) {
            const int rj = row2(V, j);
            const fc_real *xj2 = x + rj, *yj2 = y + rj;
            const fc_real xj = x1[j], yj = y1[j], xij = xi2[j], yij = yi2[j], xjj = xj2[j], yjj = yj2[j];
            /* (i,j,j): splits i | jj and j | ij */
            o[p] = ca * a[p] + cb * b[p] + sc * (xi * yjj + xjj * yi + xj * yij + xij * yj);
            p++;
            /* (i,j,k), k > j: splits i | jk, j | ik, k | ij */
            for (int k = j + 1; k < V; k++, p++)
                o[p] = ca * a[p] + cb * b[p] +
                       sc * (xi * yj2[k] + xj2[k] * yi + xj * yi2[k] + xi2[k] * yj + x1[k] * yij + xij * y1[k]);
        }
    }
}

void fc_jet_mul(fc_real *out, const fc_real *a, const fc_real *b, int V, int d)
{
    if (!JET_ARGS_OK(V, d))
        return;
    const fc_real a0 = a[0], b0 = b[0];
    if (d >= 3)
        blk3(out, a, b, a, b, b0, a0, FC_R(1), V);
    if (d >= 2)
        blk2(out, a, b, a, b, b0, a0, FC_R(1), V);
    if (d >= 1)
        blk1(out, a, b, b0, a0, V);
    out[0] = a0 * b0;
}

void fc_jet_div(fc_real *out, const fc_real *a, const fc_real *b, int V, int d)
{
    if (!JET_ARGS_OK(V, d))
        return;
    /* q b = a  =>  q_c = (a_c - q0 b_c - sum_{nonconstant splits} q_x b_y) / b0 */
    const fc_real r = FC_R(1) / b[0];
    const fc_real q0 = a[0] * r, mq0r = -q0 * r;
    out[0] = q0;
    if (d >= 1)
        blk1(out, a, b, r, mq0r, V);
    if (d >= 2)
        blk2(out, a, b, out, b, r, mq0r, -r, V);
    if (d >= 3)
        blk3(out, a, b, out, b, r, mq0r, -r, V);
}

/* ----------------------------------------------------------- composition */

/* out = c0 + c1 u + c2 u^2 + c3 u^3 with u = a - a0 and c_k = dk[k] / k!.
 * As u0 = 0, the powers need only these blocks:
 *   (u^2)_ij  = (2 - [i = j]) u_i u_j,
 *   (u^2)_ijk = 2 sum over the distinct splits s | pair of {i,j,k} of u_s u_pair,
 *   (u^3)_ijk = (3! / a!) u_i u_j u_k: factor 1 for (i,i,i), 3 for (i,i,k) and
 *               (i,j,j), 6 for distinct indices. */
void fc_jet_compose(fc_real *out, const fc_real *a, const fc_real *dk, int V, int d)
{
    if (!JET_ARGS_OK(V, d))
        return;
    const fc_real *a1 = a + 1;
    const fc_real c1 = d >= 1 ? dk[1] : FC_R(0);
    const fc_real c2 = d >= 2 ? FC_R(0.5) * dk[2] : FC_R(0);
    if (d >= 3) {
        const fc_real c3 = dk[3] / FC_R(6);
        const fc_real t2 = c2 + c2, t3 = FC_R(3) * c3, t6 = FC_R(6) * c3;
        int p = off3_of(V);
        for (int i = 0; i < V; i++) {
            const int ri = row2(V, i);
            const fc_real *ai2 = a + ri;
            const fc_real ui = a1[i], uii = ai2[i];
            const fc_real ui2 = ui * ui;
            out[p] = c1 * a[p] + t2 * (ui * uii) + c3 * (ui2 * ui);
            p++;
            const fc_real t3ui2 = t3 * ui2;
            for (int k = i + 1; k < V; k++, p++)
                out[p] = c1 * a[p] + t2 * (ui * ai2[k] + a1[k] * uii) + t3ui2 * a1[k];
            for (int j = i + 1; j < V; j++) {
                const int rj = row2(V, j);
                const fc_real *aj2 = a + rj;
                const fc_real uj = a1[j], uij = ai2[j], ujj = aj2[j];
                out[p] = c1 * a[p] + t2 * (ui * ujj + uj * uij) + t3 * (ui * uj * uj);
                p++;
                const fc_real t6uiuj = t6 * (ui * uj);
                for (int k = j + 1; k < V; k++, p++)
                    out[p] = c1 * a[p] + t2 * (ui * aj2[k] + uj * ai2[k] + a1[k] * uij) + t6uiuj * a1[k];
            }
        }
    }
    if (d >= 2) {
        const fc_real t2 = c2 + c2;
        int p = off2_of(V);
        for (int i = 0; i < V; i++) {
            const fc_real ui = a1[i];
            out[p] = c1 * a[p] + c2 * (ui * ui);
            p++;
            const fc_real t2ui = t2 * ui;
            for (int j = i + 1; j < V; j++, p++)
                out[p] = c1 * a[p] + t2ui * a1[j];
        }
    }
    if (d >= 1)
        for (int i = 1; i <= V; i++)
            out[i] = c1 * a[i];
    out[0] = dk[0];
}

void fc_jet_exp(fc_real *out, const fc_real *a, int V, int d)
{
    if (!JET_ARGS_OK(V, d))
        return;
    const fc_real e = FC_EXP(a[0]);
    const fc_real dk[4] = {e, e, e, e};
    fc_jet_compose(out, a, dk, V, d);
}

void fc_jet_sqrt(fc_real *out, const fc_real *a, int V, int d)
{
    if (!JET_ARGS_OK(V, d))
        return;
    /* s, 1/(2s), -1/(4 s^3), 3/(8 s^5) */
    const fc_real s = FC_SQRT(a[0]);
    const fc_real h = FC_R(0.5) / s; /* 1/(2s) */
    const fc_real g = h / a[0];      /* 1/(2 s^3) */
    const fc_real dk[4] = {s, h, FC_R(-0.5) * g, FC_R(0.75) * g / a[0]};
    fc_jet_compose(out, a, dk, V, d);
}

void fc_jet_tanh(fc_real *out, const fc_real *a, int V, int d)
{
    if (!JET_ARGS_OK(V, d))
        return;
    /* t, 1 - t^2, -2t (1 - t^2), (1 - t^2)(6t^2 - 2) */
    const fc_real t = FC_TANH(a[0]);
    const fc_real t2 = t * t, s = FC_R(1) - t2;
    const fc_real dk[4] = {t, s, FC_R(-2) * t * s, s * (FC_R(6) * t2 - FC_R(2))};
    fc_jet_compose(out, a, dk, V, d);
}

void fc_jet_recip(fc_real *out, const fc_real *a, int V, int d)
{
    if (!JET_ARGS_OK(V, d))
        return;
    /* 1/x: r, -r^2, 2 r^3, -6 r^4 */
    const fc_real r = FC_R(1) / a[0];
    const fc_real r2 = r * r;
    const fc_real dk[4] = {r, -r2, FC_R(2) * r2 * r, FC_R(-6) * r2 * r2};
    fc_jet_compose(out, a, dk, V, d);
}

void fc_jet_powi(fc_real *out, const fc_real *a, int p, int V, int d)
{
    if (!JET_ARGS_OK(V, d))
        return;
    /* g^(k)(x) = p (p-1) ... (p-k+1) x^(p-k): dk[k] = fall_k * a0^(p-k), with
     * a0^m by repeated multiplication (a0^m for m < 0 as (1/a0)^-m); fall_k = 0
     * kills the terms k > p >= 0, so a0 = 0 is fine there. */
    const fc_real a0 = a[0];
    fc_real dk[FC_JET_MAX_DEGREE + 1];
    fc_real fall = FC_R(1);
    for (int k = 0; k <= d; k++) {
        const int m = p - k;
        fc_real pw = FC_R(1);
        if (fall != FC_R(0)) {
            const fc_real base = m >= 0 ? a0 : FC_R(1) / a0;
            for (int e = m >= 0 ? m : -m; e > 0; e--)
                pw *= base;
        }
        dk[k] = fall * pw;
        fall *= (fc_real)m;
    }
    fc_jet_compose(out, a, dk, V, d);
}

void fc_jet_square(fc_real *out, const fc_real *a, int V, int d)
{
    if (!JET_ARGS_OK(V, d))
        return;
    const fc_real a0 = a[0];
    const fc_real dk[4] = {a0 * a0, a0 + a0, FC_R(2), FC_R(0)};
    fc_jet_compose(out, a, dk, V, d);
}

/* -------------------------------------------------------- differentiation */

/* coefficient of h^b in d/dz_v is (b_v + 1) c_{b + e_v} */
void fc_jet_partial(fc_real *restrict out, const fc_real *restrict a, int var, int V, int d)
{
    if (V < 1 || d < 1 || d > FC_JET_MAX_DEGREE)
        return;
    const int v = var;
    out[0] = a[1 + v];
    if (d >= 2) {
        /* out_i = (1 + [i = v]) a_{iv} */
        for (int i = 0; i < V; i++)
            out[1 + i] = a[i <= v ? row2(V, i) + v : row2(V, v) + i];
        out[1 + v] *= FC_R(2);
    }
    if (d >= 3) {
        /* out_ij = (1 + #{i, j = v}) a_{sorted(i, j, v)}, i <= j:
         *   j < v       -> (i, j, v) = row3(i, j) + v, row3(i, j+1) = row3(i, j) + V - j - 1
         *   v <= i      -> (v, i, j) = row3(v, i) + j
         *   i < v <= j  -> (i, v, j) = row3(i, v) + j */
        int p = off2_of(V);
        for (int i = 0; i < V; i++) {
            int r = row3(V, i, i);
            const int hi = v <= i ? row3(V, v, i) : row3(V, i, v);
            const fc_real wi = i == v ? FC_R(2) : FC_R(1);
            int j = i;
            for (; j < V && j < v; j++, p++) {
                out[p] = wi * a[r + v];
                r += V - j - 1;
            }
            if (j < V && j == v) {
                out[p] = (wi + FC_R(1)) * a[hi + j];
                j++;
                p++;
            }
            for (; j < V; j++, p++)
                out[p] = wi * a[hi + j];
        }
    }
}
