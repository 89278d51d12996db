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
    X(FC_E_QUANT_UMIN, "quantizer u_min must be finite and >= 2 x the smallest normal number (2 DBL_MIN; float: 2 FLT_MIN), so that its thresholds keep full precision")                       \
    X(FC_E_QUANT_RHO, "quantizer rho must be finite and lie in (0, 1)")                \
    X(FC_E_QUANT_LEVELS, "quantizer n_levels must be in 1.." FC_XSTR(FC_QUANT_MAX_LEVELS))       \
    X(FC_E_QUANT_OVERFLOW, "quantizer levels overflow the scalar type: lower n_levels") \
    X(FC_E_QUANT_RANGE, "|u| exceeds the quantizer's top level u_max")                \
    X(FC_E_AGENT_ORDER, "agent order n must be in 1.." FC_XSTR(FC_MAX_ORDER))          \
    X(FC_E_AGENT_SLOTS, "agent n_slots must be in 0.." FC_XSTR(FC_MAX_NEIGHBOURS))     \
    X(FC_E_AGENT_POWER, "agent powers p_1..p_{n-1} must be odd integers in 1.." FC_XSTR(FC_MAX_POWER)) \
    X(FC_E_AGENT_C, "agent gains c_1..c_n must be finite and > 0")                     \
    X(FC_E_AGENT_M, "agent gain m must be finite and > 0")                             \
    X(FC_E_AGENT_P, "agent gain p (of u) must be finite and > 0")                      \
    X(FC_E_AGENT_GAMMA, "agent gamma and gamma_nb of every step must be finite and > 0") \
    X(FC_E_AGENT_CHI, "agent chi_1..chi_n must be finite and > 0")                     \
    X(FC_E_AGENT_ETA, "agent eta_1..eta_n must be finite and > 0")                     \
    X(FC_E_AGENT_EPS_BAR, "agent eps_bar_1..eps_bar_n must be finite and >= 0")        \
    X(FC_E_AGENT_KAPPA, "agent kappa must be finite and > 0")                          \
    X(FC_E_AGENT_DELTA, "agent delta must be finite, lie in [0, 1) and be >= the quantizer's delta")                \
    X(FC_E_AGENT_ROOT_MODE, "agent root_mode must be FC_ROOT_EXACT or FC_ROOT_SMOOTH")  \
    X(FC_E_AGENT_ROOT_EPS, "agent root_eps must be finite and > 0 (the smoothed root, and the exact root at alphabar = 0)")  \
    X(FC_E_AGENT_KERNEL, "agent kernel must be FC_KERNEL_AUTO, _JETS or _CLOSED; _CLOSED needs order <= 3 and a fuzzy basis at the last step only") \
    X(FC_E_AGENT_PHI_MAX, "agent phi_max must be finite and >= 0 (0: no cap)")         \
    X(FC_E_AGENT_FLS, "agent fuzzy basis of step q must have q inputs and 1.." FC_XSTR(FC_MAX_RULES) " rules") \
    X(FC_E_AGENT_THETA0, "agent theta0 must be finite")                                \
    X(FC_E_AGENT_LAMBDA0, "agent lambda0 must be finite")                              \
    X(FC_E_AGENT_WEIGHT, "neighbour weights a_ij must be finite and >= 0")             \
    X(FC_E_AGENT_MU, "pinning gain mu must be finite and >= 0")                        \
    X(FC_E_AGENT_DT, "dt must be finite and > 0")                                      \
    X(FC_E_WORKSPACE, "workspace smaller than fc_agent_workspace_size()")              \
    X(FC_E_NONFINITE_RESULT, "the step produced a non-finite value (the loop has diverged); state unchanged") \
    X(FC_E_PLANT_KIND, "plant kind must be FC_PLANT_EXAMPLE1, FC_PLANT_EXAMPLE2 or FC_PLANT_STRICT_FEEDBACK") \
    X(FC_E_PLANT_PARAM, "plant: n_agents >= 1, substeps >= 1, finite dt > 0 and finite t, A, w") \
    X(FC_E_CAN_ENCODING, "CAN layout: encoding must be FC_CAN_INT16, FC_CAN_INT24 or FC_CAN_FLOAT32") \
    X(FC_E_CAN_VALUES, "CAN layout: n_values must be in 1..6 (FC_CAN_INT24: 1..4)")     \
    X(FC_E_CAN_LSB, "CAN layout: every fixed-point lsb must be finite, > 0 and <= FC_REAL_MAX / 2^15 (int16) or 2^23 (int24), so that every code decodes to a finite value")       \
    X(FC_E_CAN_FD, "CAN layout: CAN FD frames need FC_CAN_MAX_DATA > 8 (8: a classic-CAN-only build) and >= their length") \
    X(FC_E_CAN_PART, "CAN frame: part must be in 0..parts-1 of its layout")            \
    X(FC_E_CAN_AGENT, "CAN state frame: agent must be in 1..113 (FC_CAN_MAX_AGENT)")                      \
    X(FC_E_CAN_ID, "CAN frame: the ID is not part of the pyfc protocol")               \
    X(FC_E_CAN_DLC, "CAN frame: wrong data length or format (classic/FD) for its ID")  \
    X(FC_E_CAN_CRC, "CAN frame: CRC mismatch (corrupted payload or wrong ID)")         \
    X(FC_E_NETWORK, "network: agents must share one order, slots <= max_slots, neighbour indices in range and not self") \
    X(FC_E_PLANT_ORDER, "plant: its order n (states per agent) must be in 1.." FC_XSTR(FC_MAX_ORDER) " and match the agents'") \
    X(FC_E_PLANT_POWER, "strict-feedback plant: powers p_1..p_{n-1} must be odd integers in 1.." FC_XSTR(FC_MAX_POWER)) \
    X(FC_E_PLANT_INIT, "strict-feedback plant: not initialised (fill it, then call fc_plant_init)") \
    X(FC_E_EXPR_LENGTH, "expression: n_ops must be in 0.." FC_XSTR(FC_EXPR_MAX_OPS) " (FC_EXPR_MAX_OPS)") \
    X(FC_E_EXPR_CONSTS, "expression: n_consts must be in 0.." FC_XSTR(FC_EXPR_MAX_CONSTS) " (FC_EXPR_MAX_CONSTS) and every constant finite") \
    X(FC_E_EXPR_OPCODE, "expression: unknown opcode (not an fc_expr_opcode)")        \
    X(FC_E_EXPR_CONST, "expression: a constant index beyond n_consts")               \
    X(FC_E_EXPR_STATE, "expression: a state x_k with k outside 1..n, the plant's order") \
    X(FC_E_EXPR_EXPONENT, "expression: an integer power's exponent must lie in -" FC_XSTR(FC_EXPR_MAX_EXPONENT) ".." FC_XSTR(FC_EXPR_MAX_EXPONENT) " (FC_EXPR_MAX_EXPONENT)") \
    X(FC_E_EXPR_UNDERFLOW, "expression: an operation finds fewer operands on the stack than it takes") \
    X(FC_E_EXPR_STACK, "expression: its evaluation needs more than " FC_XSTR(FC_EXPR_MAX_STACK) " stack slots (FC_EXPR_MAX_STACK)") \
    X(FC_E_EXPR_RESULT, "expression: must leave exactly one value on the stack") \
    X(FC_E_AGENT_RESOLUTION, "agent state_resolution must be finite and >= 0 (0: exact states)") \
    X(FC_E_AGENT_GAIN_BOUND, "agent gain_bound must be finite and >= 0 (0: no projection of lambda)") \
    X(FC_E_AGENT_THETA_MAX, "agent theta_max must be finite and >= 0 (0: no projection of theta), and |theta0| <= theta_max") \
    X(FC_E_GAIN_BOUND_DT, "the sampled-loop gain bound cannot be met at this dt even with lambda = 0: lower phi_max, the gains or dt") \
    X(FC_E_AGENT_SLOPE_EPS, "agent root_slope_eps must be finite and >= 0 (0: the roots' exact derivatives)") \
    X(FC_E_CAN_LINK_KIND, "CAN link table: kind must be FC_CAN_KIND_STATE or FC_CAN_KIND_REFERENCE") \
    X(FC_E_CAN_LINK_SLOTS, "CAN link table: n_slots must be in 0..FC_MAX_NEIGHBOURS (1 for the reference)") \
    X(FC_E_CAN_LINK_AGENT, "CAN link table: own and n_agents in 1..113; neighbour ids distinct, in 1..n_agents, not own") \
    X(FC_E_CAN_LINK_TIMEOUT, "CAN link table: timeout must be >= 0 ticks (0: never lost)") \
    X(FC_E_NOT_INITIALISED, "the instance was never initialised, or its init failed: call its init and check the status") \
    X(FC_E_CAN_TICK, "CAN tick: out of range (the counter's tick below LONG_MIN, or a link table's now outside 0..FC_CAN_LINK_TICK_MAX)") \
    X(FC_E_AUTH, "authentication: the frame's MAC does not verify (forged, corrupted, or replayed 256 ticks or more late)") \
    X(FC_E_AUTH_MAC_BYTES, "authentication: mac_bytes (the truncated MAC's length) must be in 4..16") \
    X(FC_E_AUTH_FD, "authentication: secured frames are CAN FD (the smallest FD length >= inner frame + MAC) and must fit FC_CAN_MAX_DATA: a classic-CAN-only build (8) cannot authenticate")

#define FC_STATUS_ENUM_ITEM(name, msg) name,
typedef enum { FC_STATUS_LIST(FC_STATUS_ENUM_ITEM) FC_STATUS_COUNT } fc_status;
#undef FC_STATUS_ENUM_ITEM

/* A static, human-readable message for a status; never NULL. */
const char *fc_status_message(int status);

/* The enum's name of a status ("FC_E_QUANT_RHO"); never NULL. */
const char *fc_status_name(int status);

#endif /* PYFC_FC_STATUS_H */
