"""Tagged, arbitrarily nestable forward-mode dual numbers (pure Python).

A ``Dual(value, eps, tag)`` represents ``value + eps * d_tag`` with d_tag^2 = 0.
``value`` and ``eps`` may themselves be Duals carrying *older* (smaller) tags, so
nesting gives exact higher derivatives. Tags are integers handed out by a global
counter; every call to :func:`partial` seeds a fresh tag, which is larger than any
tag in existence at that moment. Invariant: the tag of a Dual is larger than every
tag found inside its ``value``/``eps``. A binary operation works at the level of
the larger of its operands' top tags and treats the other operand as a constant
at that level. This makes the derivative operator safe against perturbation
confusion (Siskind & Pearlmutter): a perturbation introduced by an outer
``partial`` is never mistaken for an inner one.

Every elementary function here (``exp``, ``log``, ``sqrt``, ``tanh``, ``sin``,
``cos``, ``sign``, ``odd_root_*``) accepts a plain float or a Dual of any depth.
Comparisons between Duals (and floats) compare fully-stripped primal values.
"""
from __future__ import annotations

import itertools
import math

__all__ = [
    "Dual", "new_tag", "primal", "partial", "derivative", "gradient",
    "add", "sub", "mul", "div", "neg", "power",
    "exp", "log", "sqrt", "tanh", "sin", "cos", "sign", "absval",
]

_counter = itertools.count(1)


def new_tag() -> int:
    return next(_counter)


def _tag(x) -> int:
    return x.tag if isinstance(x, Dual) else 0


def _mk(v, e, t):
    """Dual(v, e, t), collapsed to v when e is an exact numeric zero."""
    if not isinstance(e, Dual) and e == 0.0:
        return v
    return Dual(v, e, t)


def primal(x) -> float:
    while isinstance(x, Dual):
        x = x.value
    return float(x)


# --------------------------------------------------------------------------- arithmetic

def add(a, b):
    ta, tb = _tag(a), _tag(b)
    if ta == 0 and tb == 0:
        return a + b
    if ta > tb:
        return Dual(add(a.value, b), a.eps, ta)
    if tb > ta:
        return Dual(add(a, b.value), b.eps, tb)
    return _mk(add(a.value, b.value), add(a.eps, b.eps), ta)


def neg(a):
    if isinstance(a, Dual):
        return Dual(neg(a.value), neg(a.eps), a.tag)
    return -a


def sub(a, b):
    return add(a, neg(b))


def mul(a, b):
    ta, tb = _tag(a), _tag(b)
    if ta == 0 and tb == 0:
        return a * b
    if ta > tb:
        return _mk(mul(a.value, b), mul(a.eps, b), ta)
    if tb > ta:
        return _mk(mul(a, b.value), mul(a, b.eps), tb)
    return _mk(mul(a.value, b.value),
               add(mul(a.eps, b.value), mul(a.value, b.eps)), ta)


def div(a, b):
    ta, tb = _tag(a), _tag(b)
    if ta == 0 and tb == 0:
        return a / b
    if ta > tb:  # b is a constant at this level
        return _mk(div(a.value, b), div(a.eps, b), ta)
    # tb >= ta
    av, ae = (a.value, a.eps) if ta == tb else (a, 0.0)
    bv, be = b.value, b.eps
    q = div(av, bv)
    e = div(sub(ae, mul(q, be)), bv)
    return _mk(q, e, tb)


def power(a, k: int):
    """a ** k for an integer k (any sign)."""
    if not isinstance(k, int):
        raise TypeError("only integer powers are supported on duals")
    if k == 0:
        return 1.0
    if k < 0:
        return div(1.0, power(a, -k))
    if not isinstance(a, Dual):
        return a ** k
    if k == 1:
        return a
    pk1 = power(a.value, k - 1)
    return _mk(mul(pk1, a.value), mul(float(k), mul(pk1, a.eps)), a.tag)


# --------------------------------------------------------------------------- functions

def exp(a):
    if isinstance(a, Dual):
        ev = exp(a.value)
        return _mk(ev, mul(ev, a.eps), a.tag)
    return math.exp(a)


def log(a):
    if isinstance(a, Dual):
        return _mk(log(a.value), div(a.eps, a.value), a.tag)
    return math.log(a)


def sqrt(a):
    if isinstance(a, Dual):
        s = sqrt(a.value)
        return _mk(s, div(a.eps, mul(2.0, s)), a.tag)
    return math.sqrt(a)


def tanh(a):
    if isinstance(a, Dual):
        th = tanh(a.value)
        return _mk(th, mul(sub(1.0, mul(th, th)), a.eps), a.tag)
    return math.tanh(a)


def sin(a):
    if isinstance(a, Dual):
        return _mk(sin(a.value), mul(cos(a.value), a.eps), a.tag)
    return math.sin(a)


def cos(a):
    if isinstance(a, Dual):
        return _mk(cos(a.value), neg(mul(sin(a.value), a.eps)), a.tag)
    return math.cos(a)


def sign(a) -> float:
    """Sign of the primal value (a locally constant function: derivative 0)."""
    v = primal(a)
    return 1.0 if v > 0 else (-1.0 if v < 0 else 0.0)


def absval(a):
    """|a| written as sign(a) * a (no dedicated derivative rule)."""
    return mul(sign(a), a)


# --------------------------------------------------------------------------- the Dual class

class Dual:
    __slots__ = ("value", "eps", "tag")
    __array_ufunc__ = None  # make numpy scalars defer to our reflected operators

    def __init__(self, value, eps, tag: int):
        if not isinstance(tag, int) or tag <= 0:
            raise ValueError("tag must be a positive int")
        if _tag(value) >= tag or _tag(eps) >= tag:
            raise ValueError("tag ordering violated: inner tags must be older")
        self.value = value
        self.eps = eps
        self.tag = tag

    def __repr__(self):
        return f"Dual({self.value!r}, {self.eps!r}, tag={self.tag})"

    __add__ = add
    __mul__ = mul
    __sub__ = sub
    __truediv__ = div

    def __radd__(self, o):
        return add(o, self)

    def __rsub__(self, o):
        return sub(o, self)

    def __rmul__(self, o):
        return mul(o, self)

    def __rtruediv__(self, o):
        return div(o, self)

    def __neg__(self):
        return neg(self)

    def __pos__(self):
        return self

    def __pow__(self, k):
        return power(self, k)

    def __float__(self):
        return primal(self)

    # comparisons on the primal value
    def __lt__(self, o):
        return primal(self) < primal(o)

    def __le__(self, o):
        return primal(self) <= primal(o)

    def __gt__(self, o):
        return primal(self) > primal(o)

    def __ge__(self, o):
        return primal(self) >= primal(o)

    def __eq__(self, o):
        return primal(self) == primal(o)

    def __ne__(self, o):
        return primal(self) != primal(o)

    __hash__ = None


# --------------------------------------------------------------------------- derivative operators

def _extract(y, t):
    """Coefficient of d_t in y (y: number, Dual, or nested list/tuple/dict of those)."""
    if isinstance(y, (list, tuple)):
        return type(y)(_extract(z, t) for z in y)
    if isinstance(y, dict):
        return {k: _extract(z, t) for k, z in y.items()}
    if not isinstance(y, Dual) or y.tag < t:
        return 0.0
    if y.tag == t:
        return y.eps
    # a newer tag leaked out of f (not expected); extract below it
    return _mk(_extract(y.value, t), _extract(y.eps, t), y.tag)


def partial(f, args, k: int):
    """d f(*args) / d args[k], with a fresh tag seeded on args[k].

    ``args`` may contain Duals of outer differentiation levels; the result then
    carries those outer tags (it is itself differentiable). ``f`` may return a
    number, a Dual, or a (nested) list/tuple/dict of them.
    """
    t = new_tag()
    a = list(args)
    a[k] = Dual(a[k], 1.0, t)
    return _extract(f(*a), t)


def derivative(f, x0):
    """d f(x) / dx at x0 (x0 may be an outer-level Dual)."""
    return partial(f, [x0], 0)


def gradient(f, args):
    """[d f / d args[k] for every k]."""
    return [partial(f, args, k) for k in range(len(args))]
