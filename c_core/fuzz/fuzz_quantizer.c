/* fuzz_quantizer.c - the quantizers on arbitrary configurations and input sequences.
 *
 * Properties: init accepts only finite u_min > 0, rho in (0, 1) and levels that fit;
 * an error leaves the instance byte-identical, a refused sample leaves the state and
 * *out untouched and happens only for non-finite u or |u| > u_max; every output obeys
 * the sector bound of the paper's (9)-(10): q(u) = 0 with |u| <= u_min, or
 * q(u) = u (1 + d) with |d| <= delta (up to the rounding of the thresholds);
 * the pass-through quantizer is the identity. */
#include "fuzz_util.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    fz_reader r = {data, size};
    fc_quantizer_config cfg;
    cfg.kind = fz_int(&r, 0, 2);
    cfg.reading = fz_int(&r, 0, 1);
    cfg.u_min = (fz_u8(&r) & 1) ? fz_real(&r, 1e-6, 10) : (fc_real)ldexp(1.0, (int)(fz_u8(&r) % 64) - 48);
    cfg.rho = fz_real(&r, 0, 1);
    cfg.n_levels = fz_int(&r, 1, FC_QUANT_MAX_LEVELS);
    static fc_quantizer q, before;
    memset(&q, 0x3C, sizeof q);
    before = q;
    const fc_status st = fc_quantizer_init(&q, &cfg);
    if (st != FC_OK) {
        FZ_CHECK(memcmp(&q, &before, sizeof q) == 0, "init wrote on error (%s)", fc_status_name(st));
        return 0;
    }
    FZ_CHECK(cfg.kind == FC_QUANT_NONE || (fz_finite(cfg.u_min) && cfg.u_min > 0 && cfg.rho > 0 && cfg.rho < 1),
             "init accepted u_min %g rho %g", (double)cfg.u_min, (double)cfg.rho);
    const double delta = (double)q.delta, umin = (double)cfg.u_min, umax = (double)q.u_max;
    /* the thresholds are rounded: a band edge may sit a few ulps off */
    const double tol = 64 * (double)FZ_EPS;
    double u_prev = 0;
    while (r.n > 0) {
        const uint8_t sel = fz_u8(&r);
        double u;
        if (sel & 1) /* near the previous input: the hysteresis bands */
            u = u_prev * (1 + (double)fz_real(&r, -0.3, 0.3));
        else if (sel & 2)
            u = (double)fz_real(&r, -2 * umax, 2 * umax);
        else
            u = (double)fz_real(&r, -4 * umin, 4 * umin);
        fc_real out = (fc_real)12345;
        before = q;
        const fc_status s = fc_quantizer_step(&q, (fc_real)u, &out);
        u = (double)(fc_real)u;
        if (s != FC_OK) {
            FZ_CHECK(memcmp(&q, &before, sizeof q) == 0 && out == (fc_real)12345, "a refused sample changed state");
            FZ_CHECK((s == FC_E_NONFINITE_INPUT && !isfinite(u)) ||
                         (s == FC_E_QUANT_RANGE && cfg.kind != FC_QUANT_NONE && fabs(u) > umax * (1 - tol)),
                     "refused u = %.17g (u_max %.17g): %s", u, umax, fc_status_name(s));
            continue;
        }
        FZ_CHECK(isfinite(u) && (cfg.kind == FC_QUANT_NONE || fabs(u) <= umax * (1 + tol)), "accepted u = %.17g", u);
        const double o = (double)out;
        if (cfg.kind == FC_QUANT_NONE) {
            FZ_CHECK(o == u, "pass-through changed %.17g to %.17g", u, o);
        } else if (o == 0) {
            FZ_CHECK(fabs(u) <= umin * (1 + tol), "q(%.17g) = 0 above u_min %.17g", u, umin);
        } else {
            FZ_CHECK((o > 0) == (u > 0), "q(%.17g) = %.17g: the sign", u, o);
            FZ_CHECK(fabs(o - u) <= (delta + tol) * fabs(u), "q(%.17g) = %.17g outside the sector, delta %.17g", u, o,
                     delta);
        }
        u_prev = u;
    }
    return 0;
}
