"""Input quantizers (wrap fc_quantizer): hysteresis, logarithmic, pass-through."""
from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from . import _backend
from ._arrays import real_array
from ._status import QuantizerRangeError, check

lib = _backend.get("float64").lib
KINDS = {"none": lib.FC_QUANT_NONE, "log": lib.FC_QUANT_LOG, "hysteresis": lib.FC_QUANT_HYSTERESIS}
READINGS = {"relay": lib.FC_HYST_RELAY, "literal": lib.FC_HYST_LITERAL}
MAX_LEVELS = lib.FC_QUANT_MAX_LEVELS


def rho_from_delta(delta: float) -> float:
    """delta = (1 - rho)/(1 + rho)  <=>  rho = (1 - delta)/(1 + delta)."""
    return (1.0 - delta) / (1.0 + delta)


def _choice(value, table: dict, name: str) -> int:
    if not isinstance(value, str):
        raise TypeError(f"{name} must be a string, one of {sorted(table)}")
    if value not in table:
        raise ValueError(f"{name} must be one of {sorted(table)}, got {value!r}")
    return table[value]


def _real(value, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise TypeError(f"{name} must be a real number, got {type(value).__name__}")
    return float(value)


class Quantizer:
    """q(u) with levels u_k = rho^(1-k) u_min, k = 1..n_levels, delta = (1-rho)/(1+rho).

    Give exactly one of rho and delta. kind: "hysteresis", "log" or "none";
    reading (hysteresis only): "relay" (robust, default) or "literal"; real: the
    arithmetic, "float64" or "float32" (the firmware's).
    """

    def __init__(self, kind: str = "hysteresis", u_min: float = 0.01, *, rho: float | None = None,
                 delta: float | None = None, n_levels: int = MAX_LEVELS, reading: str = "relay",
                 real: str = "float64") -> None:
        self._be = be = _backend.get(real)
        ffi, lib = be.ffi, be.lib
        if (rho is None) == (delta is None):
            raise ValueError("give exactly one of rho (in (0, 1)) and delta (in (0, 1))")
        if delta is not None:
            delta = _real(delta, "delta")
            if not (0.0 < delta < 1.0):
                raise ValueError(f"delta must lie in (0, 1), got {delta}")
            rho = rho_from_delta(delta)
        if isinstance(n_levels, bool) or not isinstance(n_levels, (int, np.integer)):
            raise TypeError(f"n_levels must be an integer in 1..{MAX_LEVELS}")
        cfg = ffi.new("fc_quantizer_config *")
        cfg.kind = _choice(kind, KINDS, "kind")
        cfg.reading = _choice(reading, READINGS, "reading")
        cfg.u_min = _real(u_min, "u_min")
        cfg.rho = _real(rho, "rho")
        if not (-2**31 < int(n_levels) < 2**31):
            raise ValueError(f"n_levels must be in 1..{MAX_LEVELS}, got {n_levels}")
        cfg.n_levels = int(n_levels)
        self._q = ffi.new("fc_quantizer *")
        check(lib.fc_quantizer_init(self._q, cfg),
              f"Quantizer(kind={kind!r}, u_min={u_min}, rho={rho}, n_levels={n_levels})")
        self.kind, self.reading, self.real = kind, reading, real
        self.u_min, self.rho, self.n_levels = cfg.u_min, cfg.rho, cfg.n_levels

    @property
    def delta(self) -> float:
        return self._q.delta

    @property
    def u_max(self) -> float:
        """The largest ``|u|`` the code book covers (math.inf for kind 'none')."""
        return math.inf if self.kind == "none" else self._q.u_max

    @property
    def last_code(self) -> int:
        """Signed code of the last output: 0, +-(2k-1) for u_k, +-2k for u_k(1+delta)."""
        return self._be.lib.fc_quantizer_last_code(self._q)

    def levels(self) -> np.ndarray:
        """Output magnitude of each code 0..2 n_levels."""
        return np.array(self._be.ffi.unpack(self._q.magnitude, 2 * self.n_levels + 1))

    def reset(self) -> None:
        """Back to the initial state (no level held)."""
        self._be.lib.fc_quantizer_reset(self._q)

    def step(self, u: float) -> float:
        """q(u) for one sample, in the quantizer's arithmetic (its state advances)."""
        out = self._be.ffi.new("fc_real *")
        check(self._be.lib.fc_quantizer_step(self._q, _real(u, "u"), out), "Quantizer.step(u)")
        return out[0]

    def run(self, u: ArrayLike) -> np.ndarray:
        """Quantize a sequence (continuing from the current state), in the quantizer's arithmetic."""
        be = self._be
        uv = real_array(u, "u", (None,), be.dtype)
        out = np.empty_like(uv)
        done = be.ffi.new("size_t *")
        status = be.lib.fc_quantizer_run(self._q, be.buffer(uv), be.buffer(out), uv.size, done)
        check(status, f"Quantizer.run(u) at sample {done[0]} (u = {uv[done[0]] if done[0] < uv.size else None})")
        return out
