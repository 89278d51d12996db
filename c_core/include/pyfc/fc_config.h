/* fc_config.h - scalar type and compile-time capacities of the pyfc C core.
 *
 * Every capacity can be overridden with -D at build time; the checks below
 * reject values the core cannot honour. Nothing in the core allocates: all
 * arrays are sized by these macros or supplied by the caller. */
#ifndef PYFC_FC_CONFIG_H
#define PYFC_FC_CONFIG_H

/* cffi parses these headers after preprocessing with FC_CDEF_PARSE defined;
 * it knows the fixed-width types itself and cannot parse libc's headers. */
#ifndef FC_CDEF_PARSE
#include <limits.h>
#include <stddef.h>
#include <stdint.h>
#endif

/* The controller's arithmetic: double, or float with -DFC_REAL_FLOAT (the firmware's). */
#ifdef FC_REAL_FLOAT
typedef float fc_real;
#else
typedef double fc_real;
#endif

/* The plant's (fc_plant.h, fc_expr.h): physics, not the controller's arithmetic, so
 * double in every build unless -DFC_PLANT_FLOAT asks for a float model on a target
 * without a double FPU. A float plant freezes slow states (x_1 += h x_2^3 drops
 * increments below half an ulp of x_1), which a deployed float controller's real
 * plant does not do: the controller sees the plant's state rounded to fc_real (its
 * measurement) and the plant receives q(u) widened back. */
#ifdef FC_PLANT_FLOAT
typedef float fc_plant_real;
#else
typedef double fc_plant_real;
#endif

/* Highest system order n (states per agent). */
#ifndef FC_MAX_ORDER
#define FC_MAX_ORDER 4
#endif
/* Largest odd power p_{i,k} of the strict-feedback chain. */
#ifndef FC_MAX_POWER
#define FC_MAX_POWER 9
#endif
/* Most neighbours one agent may have. */
#ifndef FC_MAX_NEIGHBOURS
#define FC_MAX_NEIGHBOURS 8
#endif
/* Most rules M of one fuzzy basis. */
#ifndef FC_MAX_RULES
#define FC_MAX_RULES 16
#endif
/* Most inputs of one fuzzy basis: step q of the design uses q inputs. */
#ifndef FC_MAX_FLS_INPUTS
#define FC_MAX_FLS_INPUTS FC_MAX_ORDER
#endif
/* Most magnitude levels u_k of a quantizer (the code book). */
#ifndef FC_QUANT_MAX_LEVELS
#define FC_QUANT_MAX_LEVELS 96
#endif

/* Plant expressions (fc_expr.h): operations and constants of one program,
 * the stack slots its evaluation may use, and the largest |k| of x^k. */
#ifndef FC_EXPR_MAX_OPS
#define FC_EXPR_MAX_OPS 32
#endif
#ifndef FC_EXPR_MAX_CONSTS
#define FC_EXPR_MAX_CONSTS 16
#endif
#ifndef FC_EXPR_MAX_STACK
#define FC_EXPR_MAX_STACK 8
#endif
#ifndef FC_EXPR_MAX_EXPONENT
#define FC_EXPR_MAX_EXPONENT 16
#endif

/* The odd root of stage q is smoothed at this multiple of the noise its input
 * carries from the states' resolution (fc_agent_config.state_resolution). */
#ifndef FC_ROOT_NOISE_MARGIN
#define FC_ROOT_NOISE_MARGIN 3
#endif

#if FC_MAX_ORDER < 1 || FC_MAX_ORDER > 4
#error "FC_MAX_ORDER must be in 1..4 (the exact derivatives use jets of degree <= 3)"
#endif
#if FC_MAX_POWER < 1 || FC_MAX_POWER > 15 || FC_MAX_POWER % 2 == 0
#error "FC_MAX_POWER must be odd, in 1..15"
#endif
#if FC_MAX_NEIGHBOURS < 1 || FC_MAX_NEIGHBOURS > 64
#error "FC_MAX_NEIGHBOURS must be in 1..64"
#endif
#if FC_MAX_RULES < 1 || FC_MAX_RULES > 64
#error "FC_MAX_RULES must be in 1..64"
#endif
#if FC_MAX_FLS_INPUTS < FC_MAX_ORDER
#error "FC_MAX_FLS_INPUTS must be at least FC_MAX_ORDER"
#endif
#if FC_QUANT_MAX_LEVELS < 1 || FC_QUANT_MAX_LEVELS > 1000
#error "FC_QUANT_MAX_LEVELS must be in 1..1000"
#endif

#if FC_EXPR_MAX_OPS < 1 || FC_EXPR_MAX_OPS > 255
#error "FC_EXPR_MAX_OPS must be in 1..255"
#endif
#if FC_EXPR_MAX_CONSTS < 1 || FC_EXPR_MAX_CONSTS > 127
#error "FC_EXPR_MAX_CONSTS must be in 1..127 (an operation's argument is an int8_t)"
#endif
#if FC_EXPR_MAX_STACK < 1 || FC_EXPR_MAX_STACK > 64
#error "FC_EXPR_MAX_STACK must be in 1..64"
#endif
#if FC_EXPR_MAX_EXPONENT < 1 || FC_EXPR_MAX_EXPONENT > 127
#error "FC_EXPR_MAX_EXPONENT must be in 1..127 (an operation's argument is an int8_t)"
#endif

#endif /* PYFC_FC_CONFIG_H */
