"""Plant expressions: strings in t and x1..xn compiled to the C core's postfix programs (fc_expr).

The language (docs/plant.md): numbers, t, x1..xn, pi; + - * / and unary - and +; ``**``
with an integer literal exponent in -FC_EXPR_MAX_EXPONENT..FC_EXPR_MAX_EXPONENT; the
functions sin cos tan tanh exp sqrt abs arctan of one argument. Anything else is refused
with the expression in the message.

The text is read with ``ast.parse`` only: compiled and evaluated as Python, ``9**9**9``
would compute a number with 370 million digits (and compile() folds constant
subexpressions in Python's own arithmetic). Nothing is folded here
except a sign on a literal (-0.5 is one constant), so C evaluates the operations in the
order they are written, and an expression costs what it says (at most FC_EXPR_MAX_OPS
operations, each bounded).
"""
from __future__ import annotations

import ast
import copy
import dataclasses
import math
from typing import Callable, Sequence

import numpy as np

from ._core import lib
from ._status import message, name

FUNCTIONS = {"sin": lib.FC_EXPR_SIN, "cos": lib.FC_EXPR_COS, "tan": lib.FC_EXPR_TAN, "tanh": lib.FC_EXPR_TANH,
             "exp": lib.FC_EXPR_EXP, "sqrt": lib.FC_EXPR_SQRT, "abs": lib.FC_EXPR_ABS,
             "arctan": lib.FC_EXPR_ATAN}
CONSTANTS = {"pi": math.pi}
NUMPY = {"sin": np.sin, "cos": np.cos, "tan": np.tan, "tanh": np.tanh, "exp": np.exp, "sqrt": np.sqrt,
         "abs": np.abs, "arctan": np.arctan, "pi": np.pi}
_BINARY = {ast.Add: lib.FC_EXPR_ADD, ast.Sub: lib.FC_EXPR_SUB, ast.Mult: lib.FC_EXPR_MUL, ast.Div: lib.FC_EXPR_DIV}
_OPERATOR_TEXT = {ast.Mod: "%", ast.FloorDiv: "//", ast.MatMult: "@", ast.LShift: "<<", ast.RShift: ">>",
                  ast.BitOr: "|", ast.BitXor: "^", ast.BitAnd: "&", ast.Not: "not", ast.Invert: "~"}
_NODE_TEXT = {ast.Compare: "comparison", ast.IfExp: "conditional expression", ast.BoolOp: "and/or",
              ast.Subscript: "subscript", ast.Lambda: "lambda", ast.List: "list", ast.Tuple: "tuple"}
MAX_OPS = lib.FC_EXPR_MAX_OPS
MAX_CONSTS = lib.FC_EXPR_MAX_CONSTS
MAX_EXPONENT = lib.FC_EXPR_MAX_EXPONENT
MAX_TEXT = 64 * MAX_OPS  # characters: room for every operation with a long constant


class ExpressionError(ValueError):
    """An expression the plant cannot evaluate; the message quotes it."""


@dataclasses.dataclass(frozen=True)
class Program:
    """One expression compiled: its postfix operations (opcode, argument) and constants."""
    text: str
    n_states: int
    ops: tuple[tuple[int, int], ...]
    consts: tuple[float, ...]
    tree: ast.Expression = dataclasses.field(repr=False, compare=False)

    @property
    def is_zero(self) -> bool:
        """The empty program: an absent term."""
        return not self.ops

    def fill(self, e) -> None:
        """Writes the program into a cffi ``fc_expr *`` and checks it with fc_expr_init."""
        e.n_ops, e.n_consts = len(self.ops), len(self.consts)
        for j, (code, arg) in enumerate(self.ops):
            e.op[j].code, e.op[j].arg = code, arg
        for j, v in enumerate(self.consts):
            e.k[j] = v
        st = lib.fc_expr_init(e, self.n_states)
        if st != lib.FC_OK:
            raise ExpressionError(f"{message(st)} [{name(st)}] in {self.text!r}")


def _names(tree: ast.AST) -> set[str]:
    """Every name and attribute the text mentions (what Python's compile would look up)."""
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Name):
            out.add(node.id)
        elif isinstance(node, ast.Attribute):
            out.add(node.attr)
    return out


def _number(node: ast.AST, text: str) -> float | None:
    """The value of a numeric literal (None if the node is not one)."""
    if not isinstance(node, ast.Constant):
        return None
    v, written = node.value, ast.get_source_segment(text, node) or ast.unparse(node)
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ExpressionError(f"unsupported constant {written} in {text!r} (numbers only)")
    try:
        f = float(v)
    except OverflowError:
        raise ExpressionError(f"constant {written[:20]}... is too large in {text[:60]!r}") from None
    if not math.isfinite(f):
        raise ExpressionError(f"constant {written} is not finite in {text!r}")
    return f


def _exponent(node: ast.AST, text: str) -> int:
    sign, inner = 1, node
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
        sign, inner = (-1 if isinstance(node.op, ast.USub) else 1), node.operand
    v = inner.value if isinstance(inner, ast.Constant) else None
    if isinstance(v, float) and v.is_integer():
        v = int(v)
    if not isinstance(v, int) or isinstance(v, bool) or abs(v) > MAX_EXPONENT:
        raise ExpressionError(f"the exponent of ** must be an integer literal in -{MAX_EXPONENT}..{MAX_EXPONENT} "
                              f"(x1**2, x1**-1; sqrt and exp for others), got "
                              f"{ast.get_source_segment(text, node) or ast.unparse(node)!r} in {text!r}")
    return sign * v


class _Emitter:
    def __init__(self, text: str, n: int):
        self.text, self.n = text, n
        self.ops: list[tuple[int, int]] = []
        self.consts: list[float] = []
        self._const_index: dict[str, int] = {}

    def op(self, code: int, arg: int = 0) -> None:
        if len(self.ops) == MAX_OPS:
            raise ExpressionError(f"{self.text!r} needs more than FC_EXPR_MAX_OPS = {MAX_OPS} operations")
        self.ops.append((int(code), int(arg)))

    def const(self, v: float) -> None:
        key = v.hex()  # keeps 0.0 and -0.0 apart
        if key not in self._const_index:
            if len(self.consts) == MAX_CONSTS:
                raise ExpressionError(f"{self.text!r} needs more than FC_EXPR_MAX_CONSTS = {MAX_CONSTS} "
                                      f"distinct constants")
            self._const_index[key] = len(self.consts)
            self.consts.append(v)
        self.op(lib.FC_EXPR_CONST, self._const_index[key])

    def unsupported(self, what: str):
        raise ExpressionError(f"unsupported syntax ({what}) in {self.text!r}; allowed: numbers, t, x1..x{self.n}, "
                              f"pi, + - * /, ** with an integer literal exponent, {', '.join(sorted(FUNCTIONS))}")

    def emit(self, node: ast.AST) -> None:
        value = _number(node, self.text)
        if value is not None:
            self.const(value)
        elif isinstance(node, ast.Name):
            if node.id == "t":
                self.op(lib.FC_EXPR_T)
            elif node.id in CONSTANTS:
                self.const(CONSTANTS[node.id])
            elif node.id in FUNCTIONS:
                self.unsupported(f"{node.id} without an argument: write {node.id}(...)")
            else:  # x1..xn: _names has checked the rest
                self.op(lib.FC_EXPR_X, int(node.id[1:]) - 1)
        elif isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.UAdd):
            self.emit(node.operand)
        elif isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub):
            literal = _number(node.operand, self.text)
            if literal is not None:  # -0.5 is one constant (exact in any precision)
                self.const(float(-node.operand.value))
            else:
                self.emit(node.operand)
                self.op(lib.FC_EXPR_NEG)
        elif isinstance(node, ast.BinOp) and isinstance(node.op, ast.Pow):
            k = _exponent(node.right, self.text)
            self.emit(node.left)
            self.op(lib.FC_EXPR_POWI, k)
        elif isinstance(node, ast.BinOp) and type(node.op) in _BINARY:
            self.emit(node.left)
            self.emit(node.right)
            self.op(_BINARY[type(node.op)])
        elif isinstance(node, ast.Call):
            fn = node.func.id if isinstance(node.func, ast.Name) else None
            if fn not in FUNCTIONS:
                self.unsupported(f"a call of {ast.unparse(node.func)}")
            if len(node.args) != 1 or node.keywords or isinstance(node.args[0], ast.Starred):
                self.unsupported(f"{fn} takes exactly one argument")
            self.emit(node.args[0])
            self.op(FUNCTIONS[fn])
        elif isinstance(node, (ast.BinOp, ast.UnaryOp)):
            self.unsupported(f"operator {_OPERATOR_TEXT.get(type(node.op), type(node.op).__name__)!r}")
        else:
            kind = _NODE_TEXT.get(type(node), type(node).__name__.lower())
            part = ast.get_source_segment(self.text, node) or ast.unparse(node)
            self.unsupported(kind if part == self.text else f"{kind} {part!r}")


def compile_expression(text: str, n: int) -> Program:
    """Compiles one expression in t and x1..x{n}; raises ExpressionError quoting it."""
    if not isinstance(text, str):
        raise ExpressionError(f"must be a string expression, got {text!r}")
    text = text.strip()
    if len(text) > MAX_TEXT:  # parsing costs what the text is long: bounded before parsing
        raise ExpressionError(f"invalid expression {text[:40]!r}...: {len(text)} characters long, at most {MAX_TEXT}")
    try:
        tree = ast.parse(text, mode="eval")
    except SyntaxError as exc:
        raise ExpressionError(f"invalid expression {text!r}: {exc.msg}") from None
    except ValueError as exc:  # an integer literal beyond Python's digit limit, a NUL byte
        raise ExpressionError(f"invalid expression {text[:40]!r}: {exc}") from None
    except (RecursionError, MemoryError):
        raise ExpressionError(f"invalid expression {text[:40]!r}...: too deeply nested") from None
    allowed = {"t", *FUNCTIONS, *CONSTANTS, *(f"x{i + 1}" for i in range(n))}
    unknown = _names(tree) - allowed
    if unknown:
        raise ExpressionError(f"unknown names {sorted(unknown)} in {text!r}; allowed: t, x1..x{n}, "
                              f"{', '.join(sorted({*FUNCTIONS, *CONSTANTS}))}")
    # every operation comes from at most one node: a bound on the size before recursing
    if sum(1 for _ in ast.walk(tree)) > 8 * MAX_OPS:
        raise ExpressionError(f"{text[:40]!r}... needs more than FC_EXPR_MAX_OPS = {MAX_OPS} operations")
    em = _Emitter(text, n)
    body = tree.body
    if _number(body, text) == 0.0 and not math.copysign(1.0, float(body.value)) < 0:
        return Program(text, n, (), (), tree)  # "0": an absent term
    em.emit(body)
    return Program(text, n, tuple(em.ops), tuple(em.consts), tree)


class _Literals(ast.NodeTransformer):
    """Numbers become names bound to np.float64 values: nothing folds, and 1/0 gives inf
    (as in C) instead of raising."""

    def __init__(self):
        self.values: dict[str, np.float64] = {}

    def visit_Constant(self, node):
        key = f"_k{len(self.values)}"
        self.values[key] = np.float64(node.value)
        return ast.copy_location(ast.Name(id=key, ctx=ast.Load()), node)


def numpy_function(programs: Sequence[Program], n: int) -> Callable:
    """f(t, x) -> (N, n): the programs' expressions evaluated by numpy, vectorised over the
    agents (the pure-Python plant; agrees with C to the last few ulp of numpy's math)."""
    codes, env = [], dict(NUMPY)
    for j, prog in enumerate(programs):
        lit = _Literals()
        tree = ast.fix_missing_locations(lit.visit(ast.Expression(body=copy.deepcopy(prog.tree.body))))
        env.update({f"{k}_{j}": v for k, v in lit.values.items()})
        for node in ast.walk(tree):
            if isinstance(node, ast.Name) and node.id in lit.values:
                node.id = f"{node.id}_{j}"
        codes.append(None if prog.is_zero else compile(tree, prog.text, "eval"))

    def fn(t, x):
        scope = dict(env, t=t, **{f"x{i + 1}": x[:, i] for i in range(n)})
        out = np.zeros_like(x)
        for k, code in enumerate(codes):
            if code is not None:
                out[:, k] = eval(code, {"__builtins__": {}}, scope)  # noqa: S307 - names and syntax checked
        return out

    return fn

