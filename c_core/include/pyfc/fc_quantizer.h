/* fc_quantizer.h - input quantizers: hysteresis, logarithmic, pass-through.
 *
 * Levels u_k = rho^(1-k) u_min (k = 1..n_levels), delta = (1-rho)/(1+rho).
 * Outputs are coded as a signed integer: code 0 is 0, odd code 2k-1 is u_k,
 * even code 2k is u_k (1+delta) (the hysteresis quantizer's extra levels).
 *
 * Logarithmic (memoryless):   u_k  if  u_k/(1+delta) < |u| <= u_k/(1-delta),
 *                             0    if  |u| <= u_min/(1+delta).
 * Hysteresis (Zhou, Wen & Yang 2014), two direction columns:
 *   rising  |u|:  0 on [0, u_1],  u_k on (u_k, u_k/(1-delta)],  u_k(1+delta) on (u_k/(1-delta), u_{k+1}]
 *   falling |u|:  0 on [0, u_1/(1+delta)),  u_k on (u_k/(1+delta), u_k],  u_k(1+delta) on (u_k, u_k/(1-delta)]
 * The direction at sample t is s = sgn(u_t)(u_t - u_{t-1}): the sampled d|u|/dt,
 * positive after a sign change. s = 0 (an unchanged input) holds the output.
 *   FC_HYST_RELAY   keeps the last output while it is admissible for the current
 *                   input under either column, else switches by s (robust reading).
 *   FC_HYST_LITERAL uses the column of s alone (toggles inside overlap bands).
 * Adjacent bands meet at the single threshold u_k/(1-delta) (= u_{k+1}/(1+delta)
 * in exact arithmetic), so every |u| has exactly one band per column.
 * Inputs beyond u_max = u_{n_levels}/(1-delta) are refused with FC_E_QUANT_RANGE. */
#ifndef PYFC_FC_QUANTIZER_H
#define PYFC_FC_QUANTIZER_H

#include "fc_config.h"
#include "fc_status.h"

typedef enum { FC_QUANT_NONE = 0, FC_QUANT_LOG = 1, FC_QUANT_HYSTERESIS = 2 } fc_quant_kind;
typedef enum { FC_HYST_RELAY = 0, FC_HYST_LITERAL = 1 } fc_hyst_reading;

typedef struct {
    int kind;     /* fc_quant_kind */
    int reading;  /* fc_hyst_reading; used by FC_QUANT_HYSTERESIS only */
    fc_real u_min; /* > 0 */
    fc_real rho;   /* in (0, 1) */
    int n_levels;  /* 1..FC_QUANT_MAX_LEVELS */
} fc_quantizer_config;

#define FC_QUANT_CODES (2 * FC_QUANT_MAX_LEVELS + 1)

typedef struct {
    fc_quantizer_config cfg;
    /* derived by init */
    fc_real delta;
    fc_real u_max;
    fc_real magnitude[FC_QUANT_CODES]; /* output magnitude of each code */
    fc_real rise[FC_QUANT_CODES];      /* rising: code c needs |u| > rise[c] (c >= 1) */
    fc_real fall[FC_QUANT_CODES];      /* falling: code c needs |u| > fall[c] (c >= 1) */
    fc_real log_upper[FC_QUANT_MAX_LEVELS + 1]; /* log: level k up to log_upper[k] */
    /* state */
    fc_real last_u;
    int last_code; /* signed */
} fc_quantizer;

/* Validates cfg and precomputes the levels and thresholds; then resets. */
fc_status fc_quantizer_init(fc_quantizer *q, const fc_quantizer_config *cfg);

/* Back to the initial state: last output 0, last input 0. */
void fc_quantizer_reset(fc_quantizer *q);

/* One sample. On error *out and the state are left unchanged. */
fc_status fc_quantizer_step(fc_quantizer *q, fc_real u, fc_real *out);

/* n samples; stops at the first error, with *n_done samples written. */
fc_status fc_quantizer_run(fc_quantizer *q, const fc_real *u, fc_real *out, size_t n,
                           size_t *n_done);

/* The signed code of the last output (0 after reset). */
int fc_quantizer_last_code(const fc_quantizer *q);

#endif /* PYFC_FC_QUANTIZER_H */
