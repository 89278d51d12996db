"""Leader reference signals y_r(t) with exact derivatives."""
from __future__ import annotations

import math

import numpy as np


class Reference:
    """y_r(t) = offset + amplitude sin(omega t + phase) (amplitude 0: a constant)."""

    def __init__(self, offset: float = 0.0, amplitude: float = 0.0, omega: float = 0.0, phase: float = 0.0):
        for name, v in (("offset", offset), ("amplitude", amplitude), ("omega", omega), ("phase", phase)):
            if not math.isfinite(float(v)):
                raise ValueError(f"reference {name} must be finite")
        self.offset, self.amplitude, self.omega, self.phase = float(offset), float(amplitude), float(omega), float(phase)

    def derivatives(self, t: float, n: int) -> np.ndarray:
        """[y_r, y_r', ..., y_r^(n)] at t."""
        out = np.empty(n + 1)
        a, w, th = self.amplitude, self.omega, self.omega * t + self.phase
        for k in range(n + 1):
            out[k] = a * w**k * math.sin(th + k * math.pi / 2)
        out[0] += self.offset
        return out

    def value(self, t) -> np.ndarray:
        return self.offset + self.amplitude * np.sin(self.omega * np.asarray(t) + self.phase)
