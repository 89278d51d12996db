/* fc_status.h - status codes (0 = OK) and their messages.
 *
 * One code per failed rule, so that a caller (and the Python bindings) can
 * say which parameter is wrong and what range it must lie in. */
#ifndef PYFC_FC_STATUS_H
#define PYFC_FC_STATUS_H

#include "fc_config.h"

#define FC_STR(x) #x
#define FC_XSTR(x) FC_STR(x)

/* X(name, message): the single list both the enum and the messages come from. */
#define FC_STATUS_LIST(X)                                                              \
    X(FC_OK, "ok")                                                                     \
    X(FC_E_NULL, "a required pointer argument is NULL")                                \
    X(FC_E_NONFINITE_INPUT, "an input value is NaN or infinite")                       \
    X(FC_E_FUZZY_OVERFLOW, "fuzzy input so far from a centre that (x - c)^2 / (2 sigma^2) overflows") \
    X(FC_E_FUZZY_INPUTS, "fuzzy n_inputs must be in 1.." FC_XSTR(FC_MAX_FLS_INPUTS))             \
    X(FC_E_FUZZY_RULES, "fuzzy n_rules must be in 1.." FC_XSTR(FC_MAX_RULES))                    \
    X(FC_E_FUZZY_CENTRE, "fuzzy centres must be finite")                               \
    X(FC_E_FUZZY_WIDTH, "fuzzy widths (sigma) must be finite and > 0")                 \
    X(FC_E_QUANT_KIND, "quantizer kind must be FC_QUANT_NONE, _LOG or _HYSTERESIS")    \
    X(FC_E_QUANT_READING, "hysteresis reading must be FC_HYST_RELAY or FC_HYST_LITERAL") \
    X(FC_E_QUANT_UMIN, "quantizer u_min must be finite and > 0")                       \
    X(FC_E_QUANT_RHO, "quantizer rho must be finite and lie in (0, 1)")                \
    X(FC_E_QUANT_LEVELS, "quantizer n_levels must be in 1.." FC_XSTR(FC_QUANT_MAX_LEVELS))       \
    X(FC_E_QUANT_OVERFLOW, "quantizer levels overflow the scalar type: lower n_levels") \
    X(FC_E_QUANT_RANGE, "|u| exceeds the quantizer's top level u_max")

#define FC_STATUS_ENUM_ITEM(name, msg) name,
typedef enum { FC_STATUS_LIST(FC_STATUS_ENUM_ITEM) FC_STATUS_COUNT } fc_status;
#undef FC_STATUS_ENUM_ITEM

/* A static, human-readable message for a status; never NULL. */
const char *fc_status_message(int status);

/* The enum's name of a status ("FC_E_QUANT_RHO"); never NULL. */
const char *fc_status_name(int status);

#endif /* PYFC_FC_STATUS_H */
