/* consumer: links pyfc::core and uses it the way a firmware does: a caller-owned
 * quantizer, init (validates), step; and a status message. Exit 0 when the core's
 * fc_real is the one the package says it was built with, and the calls behave. */
#include <stdio.h>

#include "pyfc/fc.h"

int main(void)
{
    fc_quantizer_config cfg = {0};
    fc_quantizer q;
    fc_real qu = 0;
    fc_status st;
    int is_float = sizeof(fc_real) == sizeof(float);

    cfg.kind = FC_QUANT_HYSTERESIS;
    cfg.reading = FC_HYST_RELAY;
    cfg.u_min = (fc_real)0.02;
    cfg.rho = (fc_real)0.6;
    cfg.n_levels = 20;
    st = fc_quantizer_init(&q, &cfg);
    if (st != FC_OK) {
        printf("fc_quantizer_init: %s\n", fc_status_message(st));
        return 1;
    }
    st = fc_quantizer_step(&q, (fc_real)0.5, &qu);
    printf("fc_real is %s; q(0.5) = %g; a bad rho: %s\n", is_float ? "float" : "double", (double)qu,
           fc_status_name(FC_E_QUANT_RHO));
    return (st == FC_OK && qu > 0 && is_float == EXPECT_FLOAT) ? 0 : 1;
}
