/* fc_expr.c - plant expressions: check a postfix program once, evaluate it on a fixed stack. */
#include "pyfc/fc_expr.h"
#include "fc_math.h"

/* values an operation takes from the stack (-1: unknown opcode) */
static int operands(int code)
{
    switch (code) {
    case FC_EXPR_CONST:
    case FC_EXPR_T:
    case FC_EXPR_X:
        return 0;
    case FC_EXPR_ADD:
    case FC_EXPR_SUB:
    case FC_EXPR_MUL:
    case FC_EXPR_DIV:
        return 2;
    default:
        return code > FC_EXPR_DIV && code < FC_EXPR_OPCODE_END ? 1 : -1;
    }
}

static fc_status check(const fc_expr *e, int n_states, int *depth, int *mask)
{
    if (e->n_ops < 0 || e->n_ops > FC_EXPR_MAX_OPS)
        return FC_E_EXPR_LENGTH;
    if (e->n_consts < 0 || e->n_consts > FC_EXPR_MAX_CONSTS)
        return FC_E_EXPR_CONSTS;
    for (int j = 0; j < e->n_consts; j++)
        if (!FC_IS_FINITE(e->k[j]))
            return FC_E_EXPR_CONSTS;
    int sp = 0;
    for (int i = 0; i < e->n_ops; i++) {
        const int code = e->op[i].code, arg = e->op[i].arg, takes = operands(code);
        if (takes < 0)
            return FC_E_EXPR_OPCODE;
        if (code == FC_EXPR_CONST && (arg < 0 || arg >= e->n_consts))
            return FC_E_EXPR_CONST;
        if (code == FC_EXPR_X) {
            if (arg < 0 || arg >= n_states)
                return FC_E_EXPR_STATE;
            *mask |= 1 << arg;
        }
        if (code == FC_EXPR_POWI && (arg < -FC_EXPR_MAX_EXPONENT || arg > FC_EXPR_MAX_EXPONENT))
            return FC_E_EXPR_EXPONENT;
        if (sp < takes)
            return FC_E_EXPR_UNDERFLOW;
        sp += takes == 0 ? 1 : 1 - takes;
        if (sp > FC_EXPR_MAX_STACK)
            return FC_E_EXPR_STACK;
        if (sp > *depth)
            *depth = sp;
    }
    if (e->n_ops > 0 && sp != 1)
        return FC_E_EXPR_RESULT;
    return FC_OK;
}

fc_status fc_expr_init(fc_expr *e, int n_states)
{
    if (!e)
        return FC_E_NULL;
    e->depth = 0;
    e->state_mask = 0;
    if (n_states < 1 || n_states > FC_MAX_ORDER)
        return FC_E_PLANT_ORDER;
    int depth = 0, mask = 0;
    const fc_status st = check(e, n_states, &depth, &mask);
    if (st == FC_OK) {
        e->depth = depth;
        e->state_mask = mask;
    }
    return st;
}

/* a^k by repeated multiplication, left to right, as x * x * x is written */
static fc_plant_real powi(fc_plant_real a, int k)
{
    const int m = k < 0 ? -k : k;
    fc_plant_real r = FC_PR(1);
    if (m > 0) {
        r = a;
        for (int j = 1; j < m; j++)
            r *= a;
    }
    return k < 0 ? FC_PR(1) / r : r;
}

fc_plant_real fc_expr_eval(const fc_expr *e, fc_plant_real t, const fc_plant_real *x)
{
    /* what init did not accept (a zeroed or failed program has depth 0) cannot run */
    if (!e || e->n_ops < 0 || e->n_ops > FC_EXPR_MAX_OPS || (e->n_ops > 0 && e->depth < 1) || (!x && e->state_mask))
        return (fc_plant_real)NAN;
    /* The top of the stack lives in `top`, the values below it in s[0..sp-1] (s[0]
     * holds the initial 0 pushed down by the first operand). fc_expr_init proved that
     * every operation finds its operands and that sp stays within FC_EXPR_MAX_STACK;
     * the checks below repeat that proof per operation (one predictable branch each),
     * so that a program changed after init reads nothing out of bounds, and the
     * static analysers can see it. */
    const fc_plant_real nan = (fc_plant_real)NAN;
    fc_plant_real s[FC_EXPR_MAX_STACK];
    fc_plant_real top = FC_PR(0);
    int sp = 0;
#define PUSH(v)                                                                                    \
    do {                                                                                           \
        if (sp >= FC_EXPR_MAX_STACK)                                                               \
            return nan;                                                                            \
        s[sp++] = top;                                                                             \
        top = (v);                                                                                 \
    } while (0)
#define POP_INTO(a)                                                                                \
    do {                                                                                           \
        if (sp < 1)                                                                                \
            return nan;                                                                            \
        (a) = s[--sp];                                                                             \
    } while (0)
    for (int i = 0; i < e->n_ops; i++) {
        const fc_expr_op op = e->op[i];
        fc_plant_real a;
        switch (op.code) {
        case FC_EXPR_CONST:
            if (op.arg < 0 || op.arg >= e->n_consts || op.arg >= FC_EXPR_MAX_CONSTS)
                return nan;
            PUSH(e->k[op.arg]);
            break;
        case FC_EXPR_T: PUSH(t); break;
        case FC_EXPR_X:
            if (!x || op.arg < 0 || op.arg >= FC_MAX_ORDER)
                return nan;
            PUSH(x[op.arg]);
            break;
        case FC_EXPR_ADD: POP_INTO(a); top = a + top; break;
        case FC_EXPR_SUB: POP_INTO(a); top = a - top; break;
        case FC_EXPR_MUL: POP_INTO(a); top = a * top; break;
        case FC_EXPR_DIV: POP_INTO(a); top = a / top; break;
        case FC_EXPR_NEG: top = -top; break;
        case FC_EXPR_POWI: top = powi(top, op.arg); break;
        case FC_EXPR_SIN: top = FC_PLANT_SIN(top); break;
        case FC_EXPR_COS: top = FC_PLANT_COS(top); break;
        case FC_EXPR_TAN: top = FC_PLANT_TAN(top); break;
        case FC_EXPR_TANH: top = FC_PLANT_TANH(top); break;
        case FC_EXPR_EXP: top = FC_PLANT_EXP(top); break;
        case FC_EXPR_SQRT: top = FC_PLANT_SQRT(top); break;
        case FC_EXPR_ABS: top = FC_PLANT_FABS(top); break;
        case FC_EXPR_ATAN: top = FC_PLANT_ATAN(top); break;
        default: return nan; /* fc_expr_init refuses unknown opcodes */
        }
    }
#undef PUSH
#undef POP_INTO
    return top; /* 0 for the empty program */
}
