/* fc_expr.h - a plant expression f(t, x_1..x_n) as a postfix program.
 *
 * A program is a list of operations on a value stack, e.g. 0.5 * x1 * cos(x2):
 *   CONST 0 (k[0] = 0.5), X 0, MUL, X 1, COS, MUL
 * fc_expr_init checks it once (opcodes, operands, the stack never underflows
 * nor exceeds FC_EXPR_MAX_STACK, one value left); fc_expr_eval then cannot
 * fail: it does one bounded operation per entry (an integer power at most
 * FC_EXPR_MAX_EXPONENT multiplications and a division), on a fixed stack, with
 * no allocation. A non-finite result is returned as such: the plant's RK4
 * refuses to commit it. Values are fc_plant_real, the plant's scalar
 * (fc_config.h). pyfc compiles scenario expressions into this form
 * (pyfc/expr.py, docs/plant.md). */
#ifndef PYFC_FC_EXPR_H
#define PYFC_FC_EXPR_H

#include "fc_config.h"
#include "fc_status.h"

typedef enum {
    FC_EXPR_CONST = 1, /* push k[arg] */
    FC_EXPR_T,         /* push t */
    FC_EXPR_X,         /* push x[arg]: x_1 is arg 0 */
    FC_EXPR_ADD,       /* a b -> a + b */
    FC_EXPR_SUB,       /* a b -> a - b */
    FC_EXPR_MUL,       /* a b -> a * b */
    FC_EXPR_DIV,       /* a b -> a / b */
    FC_EXPR_NEG,       /* a -> -a */
    FC_EXPR_POWI,      /* a -> a^arg: a * a * ... left to right; 1 / a^|arg| when arg < 0; 1 when 0 */
    FC_EXPR_SIN,       /* a -> f(a), libm at the precision of fc_plant_real */
    FC_EXPR_COS,
    FC_EXPR_TAN,
    FC_EXPR_TANH,
    FC_EXPR_EXP,
    FC_EXPR_SQRT,
    FC_EXPR_ABS,
    FC_EXPR_ATAN,
    FC_EXPR_OPCODE_END /* one past the last opcode */
} fc_expr_opcode;

typedef struct {
    uint8_t code; /* fc_expr_opcode */
    int8_t arg;   /* CONST: index into k; X: state index; POWI: the exponent; else 0 */
} fc_expr_op;

typedef struct {
    /* the program, set by the caller */
    int n_ops; /* 0: the empty program, an absent term (its value is 0) */
    fc_expr_op op[FC_EXPR_MAX_OPS];
    int n_consts;
    fc_plant_real k[FC_EXPR_MAX_CONSTS];
    /* derived by fc_expr_init */
    int depth;      /* the deepest stack the evaluation reaches */
    int state_mask; /* bit j set: reads x_{j+1}; 0: a function of t alone */
} fc_expr;

/* Checks the program for states x_1..x_{n_states} and derives depth and
 * state_mask. Returns FC_OK or the first rule broken (FC_E_EXPR_*); on error
 * the derived fields are 0. */
fc_status fc_expr_init(fc_expr *e, int n_states);

/* The value at (t, x[0..n_states-1]) of a program fc_expr_init accepted
 * (0 for the empty program). NaN, which the plant's RK4 refuses to commit, for a
 * NULL program, one init never accepted, or a NULL x where the program reads states. */
fc_plant_real fc_expr_eval(const fc_expr *e, fc_plant_real t, const fc_plant_real *x);

#endif /* PYFC_FC_EXPR_H */
