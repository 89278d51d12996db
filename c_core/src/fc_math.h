/* fc_math.h - libm calls at the precision of fc_real, and of fc_plant_real for the
 * plant (private to the core). */
#ifndef PYFC_FC_MATH_H
#define PYFC_FC_MATH_H

#include <math.h>
#include "pyfc/fc_config.h"

#define FC_R(x) ((fc_real)(x))

#ifdef FC_REAL_FLOAT
#define FC_EXP expf
#define FC_SQRT sqrtf
#define FC_TANH tanhf
#define FC_CBRT cbrtf
#define FC_FABS fabsf
#define FC_POW powf
#define FC_REAL_MAX FLT_MAX
#define FC_REAL_MIN FLT_MIN /* the smallest normal number */
#else
#define FC_EXP exp
#define FC_SQRT sqrt
#define FC_TANH tanh
#define FC_CBRT cbrt
#define FC_FABS fabs
#define FC_POW pow
#define FC_REAL_MAX DBL_MAX
#define FC_REAL_MIN DBL_MIN
#endif

#define FC_PR(x) ((fc_plant_real)(x))

#ifdef FC_PLANT_FLOAT
#define FC_PLANT_SIN sinf
#define FC_PLANT_COS cosf
#define FC_PLANT_TAN tanf
#define FC_PLANT_ATAN atanf
#define FC_PLANT_TANH tanhf
#define FC_PLANT_EXP expf
#define FC_PLANT_SQRT sqrtf
#define FC_PLANT_FABS fabsf
#else
#define FC_PLANT_SIN sin
#define FC_PLANT_COS cos
#define FC_PLANT_TAN tan
#define FC_PLANT_ATAN atan
#define FC_PLANT_TANH tanh
#define FC_PLANT_EXP exp
#define FC_PLANT_SQRT sqrt
#define FC_PLANT_FABS fabs
#endif

#include <float.h>

/* isfinite is a C99 macro that works at any floating precision. */
#define FC_IS_FINITE(v) (isfinite(v))

#endif /* PYFC_FC_MATH_H */
