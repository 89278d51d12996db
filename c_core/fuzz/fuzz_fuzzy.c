/* fuzz_fuzzy.c - the Gaussian basis with its Jacobian on arbitrary rules and inputs.
 *
 * Properties: init refuses non-finite centres and widths <= 0 and leaves the instance
 * byte-identical on error; on FC_OK every phi is in [0, 1], they sum to 1, the
 * Jacobian is finite, each of its columns sums to 0 (sum phi = 1 everywhere) and
 * it matches the closed form d phi_w / d x_k = phi_w (s_k - (x_k - c_wk) / sigma_wk^2),
 * s_k = sum_v phi_v (x_k - c_vk) / sigma_vk^2; the basis alone equals the one with
 * its Jacobian; on error the outputs are untouched. */
#include "fuzz_util.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    fz_reader r = {data, size};
    const int ni = fz_int(&r, 1, FC_MAX_FLS_INPUTS), nr = fz_int(&r, 1, FC_MAX_RULES);
    fc_real centres[FC_MAX_RULES * FC_MAX_FLS_INPUTS], sigmas[FC_MAX_RULES * FC_MAX_FLS_INPUTS];
    for (int k = 0; k < FC_MAX_RULES * FC_MAX_FLS_INPUTS; k++) {
        centres[k] = fz_real(&r, -5, 5);
        sigmas[k] = fz_real(&r, 1e-3, 5);
    }
    static fc_fuzzy f, before;
    memset(&f, 0x99, sizeof f);
    before = f;
    const fc_status st = fc_fuzzy_init(&f, ni, nr, centres, sigmas);
    if (st != FC_OK) {
        FZ_CHECK(memcmp(&f, &before, sizeof f) == 0, "init wrote on error (%s)", fc_status_name(st));
        return 0;
    }
    for (int k = 0; k < ni * nr; k++)
        FZ_CHECK(fz_finite(centres[k]) && fz_finite(sigmas[k]) && sigmas[k] > 0, "init accepted entry %d", k);
    while (r.n > 0) {
        fc_real x[FC_MAX_FLS_INPUTS];
        for (int k = 0; k < FC_MAX_FLS_INPUTS; k++)
            x[k] = fz_real(&r, -20, 20);
        fc_real phi[FC_MAX_RULES], phi2[FC_MAX_RULES], jac[FC_MAX_RULES * FC_MAX_FLS_INPUTS];
        for (int k = 0; k < FC_MAX_RULES; k++)
            phi[k] = phi2[k] = (fc_real)7;
        for (int k = 0; k < FC_MAX_RULES * FC_MAX_FLS_INPUTS; k++)
            jac[k] = (fc_real)7;
        const fc_status s = fc_fuzzy_eval(&f, x, phi, jac), s2 = fc_fuzzy_eval(&f, x, phi2, NULL);
        FZ_CHECK(s == s2, "with and without the Jacobian: %s, %s", fc_status_name(s), fc_status_name(s2));
        if (s != FC_OK) {
            FZ_CHECK(s == FC_E_NONFINITE_INPUT || s == FC_E_FUZZY_OVERFLOW, "%s", fc_status_name(s));
            for (int k = 0; k < FC_MAX_RULES; k++)
                FZ_CHECK(phi[k] == 7 && phi2[k] == 7, "phi written on error");
            for (int k = 0; k < FC_MAX_RULES * FC_MAX_FLS_INPUTS; k++)
                FZ_CHECK(jac[k] == 7, "jac written on error");
            continue;
        }
        double sum = 0;
        for (int w = 0; w < nr; w++) {
            FZ_CHECK(phi[w] >= 0 && phi[w] <= 1 && phi[w] == phi2[w], "phi[%d] = %g", w, (double)phi[w]);
            sum += (double)phi[w];
        }
        FZ_CHECK(fabs(sum - 1) <= 8 * nr * (double)FZ_EPS, "sum phi = %.17g", sum);
        for (int k = 0; k < ni; k++) {
            /* the closed form in long double-free double: s_k and the scale of the column */
            double s_k = 0, scale = 0, col = 0;
            for (int v = 0; v < nr; v++) {
                const double g = ((double)x[k] - (double)f.centre[v][k]) * 2 * (double)f.half_inv_var[v][k];
                s_k += (double)phi[v] * g;
                scale += (double)phi[v] * fabs(g);
            }
            for (int w = 0; w < nr; w++) {
                const double jw = (double)jac[w * ni + k];
                FZ_CHECK(isfinite(jw), "jac[%d][%d] not finite", w, k);
                const double g = ((double)x[k] - (double)f.centre[w][k]) * 2 * (double)f.half_inv_var[w][k];
                const double want = (double)phi[w] * (s_k - g);
                const double mag = (double)phi[w] * (scale + fabs(g));
                FZ_CHECK(fabs(jw - want) <= 64 * (double)FZ_EPS * mag + 1e-300, "jac[%d][%d] = %.17g, want %.17g",
                         w, k, jw, want);
                col += jw;
            }
            FZ_CHECK(fabs(col) <= 64 * nr * (double)FZ_EPS * scale + 1e-300, "column %d sums to %.17g", k, col);
        }
    }
    return 0;
}
