"""How the states and the reference travel as CAN frames: the encoding of each group.

A scenario chooses it in an optional ``[can]`` table (the default is the
protocol's original one: int16 with lsb 2^-12, classic CAN):

    [can.state]                # an agent's n states
    encoding = "int24"         # "int16" (classic, 3 values per frame), "int24" (classic, 2 per
                               # frame, n <= 4) or "float32" (CAN FD, the whole group in one frame)
    range = [4.0, 2.0]         # fixed point: the largest |value| that must be encodable, one
                               # number or one per value; or `lsb` (the value of one count)
    [can.reference]            # y_r, y_r', ..., y_r^(n)
    encoding = "int16"
    lsb = 0.000244140625

`range = R` picks the finest power-of-two lsb whose full scale reaches R:
lsb = 2^ceil(log2(R / (2^(bits-1) - 1))); a power of two keeps every decoded
value exact in double and in float. A value beyond +-(2^(bits-1) - 1) lsb is
sent as the reserved code, "not available" (docs/can.md).
"""
from __future__ import annotations

import dataclasses
import math

from .._core import ffi, lib

ENCODINGS = {"int16": lib.FC_CAN_INT16, "int24": lib.FC_CAN_INT24, "float32": lib.FC_CAN_FLOAT32}
BITS = {"int16": 16, "int24": 24}
DEFAULT_LSB = {"int16": 2.0**-12, "int24": 2.0**-20}  # both +-8
FLOAT32_MAX = 3.4028234663852886e38


def lsb_for_range(encoding: str, value_range: float) -> float:
    """The finest power-of-two lsb of a fixed-point encoding that encodes |v| <= value_range."""
    if encoding not in BITS:
        raise ValueError(f"a range applies to the fixed-point encodings {sorted(BITS)}, not {encoding!r}")
    if not (math.isfinite(value_range) and value_range > 0):
        raise ValueError(f"range must be a finite number > 0, got {value_range!r}")
    top = 2 ** (BITS[encoding] - 1) - 1
    e = math.ceil(math.log2(value_range / top))
    while 2.0**e * top < value_range:  # guard log2's rounding
        e += 1
    while 2.0 ** (e - 1) * top >= value_range:
        e -= 1
    return 2.0**e


@dataclasses.dataclass(frozen=True)
class Group:
    """The encoding of one group of values; lsb: one for all values or one per value (fixed point)."""

    encoding: str = "int16"
    lsb: float | tuple[float, ...] | None = None  # None: DEFAULT_LSB of the encoding

    def __post_init__(self):
        if self.encoding not in ENCODINGS:
            raise ValueError(f"encoding must be one of {', '.join(ENCODINGS)}, got {self.encoding!r}")
        if self.encoding == "float32" and self.lsb is not None:
            raise ValueError("a float32 group has no lsb (its values are IEEE-754 binary32)")
        if isinstance(self.lsb, list):
            object.__setattr__(self, "lsb", tuple(float(v) for v in self.lsb))

    def lsbs(self, n: int) -> tuple[float, ...]:
        """The lsb of each of n values (zeros for float32)."""
        if self.encoding == "float32":
            return (0.0,) * n
        if self.lsb is None:
            return (DEFAULT_LSB[self.encoding],) * n
        if isinstance(self.lsb, tuple):
            if len(self.lsb) != n:
                raise ValueError(f"lsb: give one value or {n} (one per value), got {len(self.lsb)}")
            return self.lsb
        return (float(self.lsb),) * n

    def max_abs(self, n: int) -> tuple[float, ...]:
        """The largest encodable ``|value|`` of each of n values."""
        if self.encoding == "float32":
            return (FLOAT32_MAX,) * n
        top = 2 ** (BITS[self.encoding] - 1) - 1
        return tuple(top * v for v in self.lsbs(n))

    def layout(self, n: int, ffi=ffi):
        """The C core's fc_can_layout of n values (in `ffi`'s module: pyfc._core by default)."""
        lay = ffi.new("fc_can_layout *")
        lay.encoding, lay.n_values = ENCODINGS[self.encoding], n
        for k, v in enumerate(self.lsbs(n) if n <= lib.FC_CAN_MAX_VALUES else ()):
            lay.lsb[k] = v
        return lay

    def describe(self) -> str:
        if self.encoding == "float32":
            return "float32 (CAN FD)"
        lsbs = self.lsb if isinstance(self.lsb, tuple) else self.lsbs(1)
        return f"{self.encoding} lsb {', '.join(_power_of_two(v) for v in lsbs)}"


@dataclasses.dataclass(frozen=True)
class Encoding:
    """The encodings of a network's states and its reference."""

    state: Group = Group()
    reference: Group = Group()
    auth: int | None = None  # [can] auth: the MAC bytes asked for (None: no authentication); the key is never here

    @property
    def fd(self) -> bool:
        return "float32" in (self.state.encoding, self.reference.encoding)

    def override(self, state_encoding=None, state_lsb=None, reference_encoding=None, reference_lsb=None) -> "Encoding":
        """This encoding with some choices replaced (the CLI's --state-encoding, --state-lsb, ...). A
        new encoding without an lsb keeps the old lsb only if the encoding is the same."""
        return Encoding(_override(self.state, state_encoding, state_lsb),
                        _override(self.reference, reference_encoding, reference_lsb), self.auth)

    def describe(self) -> str:
        return f"states {self.state.describe()}, reference {self.reference.describe()}"


def _power_of_two(v: float) -> str:
    if isinstance(v, float) and math.isfinite(v) and v > 0 and math.log2(v).is_integer():
        return f"2^{math.log2(v):g}"
    return f"{v:g}"


def _override(g: Group, encoding, lsb) -> Group:
    if encoding is None and lsb is None:
        return g
    enc = g.encoding if encoding is None else encoding
    if lsb is None:
        lsb = g.lsb if enc == g.encoding else None
    return Group(enc, lsb)


DEFAULT = Encoding()


def parse_table(table, order: int) -> Encoding:
    """The [can] table of a scenario (a pyfc.scenario._Table, or None: the default)."""
    if table is None:
        return DEFAULT
    groups = {}
    for key, n in (("state", order), ("reference", order + 1)):
        sub = table.sub(key, required=False)
        if sub is None:
            groups[key] = Group()
            continue
        enc = sub.get("encoding", "int16", kind=str)
        if enc not in ENCODINGS:
            sub.fail("encoding", f"must be one of {', '.join(ENCODINGS)}, got {enc!r}")
        lsb, rng = sub.get("lsb", None), sub.get("range", None)
        if enc == "float32" and (lsb is not None or rng is not None):
            sub.fail("lsb" if lsb is not None else "range", "a float32 group has neither lsb nor range")
        if lsb is not None and rng is not None:
            sub.fail("range", "give either lsb or range, not both")
        chosen = None
        for name, value in (("lsb", lsb), ("range", rng)):
            if value is None:
                continue
            values = value if isinstance(value, list) else [value]
            if (not values or len(values) not in (1, n)
                    or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values)):
                sub.fail(name, f"must be one number or a list of {n} numbers (one per value)")
            if not all(math.isfinite(v) and v > 0 for v in values):
                sub.fail(name, f"must be finite and > 0, got {value!r}")
            vals = [float(v) for v in values] if name == "lsb" else [lsb_for_range(enc, float(v)) for v in values]
            chosen = vals[0] if len(values) == 1 else tuple(vals)
        sub.done()
        groups[key] = Group(enc, chosen)
    auth = _parse_auth(table)
    table.done()
    for key, n in (("state", order), ("reference", order + 1)):
        try:
            check_group(groups[key], n)
        except ValueError as exc:
            table.fail(key, str(exc))
    return Encoding(groups["state"], groups["reference"], auth)


def _parse_auth(table):
    """[can] auth = true | false, or auth.mac_bytes = 4..16 (a table: on). None: off."""
    from .auth import MAC_DEFAULT, MAC_MAX, MAC_MIN

    if "auth" not in table.data:
        return None
    raw = table.data["auth"]
    if isinstance(raw, bool):
        table.get("auth")
        return MAC_DEFAULT if raw else None
    if not isinstance(raw, dict):
        table.fail("auth", f"must be true, false or a table (auth.mac_bytes = {MAC_MIN}..{MAC_MAX}), got {raw!r}")
    sub = table.sub("auth")
    if "key" in raw:
        sub.fail("key", "the key never goes in a scenario: pass --auth-key FILE or set PYFC_AUTH_KEY")
    mac = sub.get("mac_bytes", MAC_DEFAULT, kind=int)
    if not MAC_MIN <= mac <= MAC_MAX:
        sub.fail("mac_bytes", f"must be an integer in {MAC_MIN}..{MAC_MAX} (the truncated MAC's bytes), got {mac}")
    sub.done()
    return mac


def check_group(g: Group, n: int) -> None:
    """The C core's verdict on a group of n values (ValueError naming the rule if refused)."""
    from .._status import message, name

    lay = g.layout(n)
    st = lib.fc_can_codec_init(ffi.new("fc_can_codec *"), lay, lay)
    if st != lib.FC_OK:
        raise ValueError(f"{g.describe()} for {n} values: {message(st)} [{name(st)}]")


def check(enc: Encoding, order: int) -> None:
    """The C core's verdict on the encoding of a network of this order (ValueError if refused)."""
    check_group(enc.state, order)
    check_group(enc.reference, order + 1)
