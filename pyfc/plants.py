"""Plant models: the general strict-feedback form (1) and the paper's examples (in C)."""
from __future__ import annotations

from typing import Callable

import numpy as np

from ._core import ffi, lib
from ._status import check


class StrictFeedbackPlant:
    """x_k' = x_{k+1}^{p_k} + f_k(t, x) + d_k(t) (k < n),  x_n' = u + f_n(t, x) + d_n(t).

    f(t, x) and d(t, x) take the states of all agents, x of shape (N, n), and
    return (N, n); f_k may use only x_1..x_k (strict feedback), which is the
    caller's contract. Integrated in numpy by the simulation's RK4.
    """

    def __init__(self, order: int, powers=None, f: Callable | None = None, d: Callable | None = None):
        self.order = int(order)
        self.powers = np.array([3] * (self.order - 1) if powers is None else powers, dtype=np.int64)
        if self.powers.shape != (self.order - 1,):
            raise ValueError(f"powers must have {self.order - 1} entries (p_1..p_{{n-1}})")
        self.f, self.d = f, d

    def deriv(self, t: float, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        dx = np.empty_like(x)
        dx[:, :-1] = x[:, 1:] ** self.powers
        dx[:, -1] = u
        if self.f is not None:
            dx += self.f(t, x)
        if self.d is not None:
            dx += self.d(t, x)
        return dx

    def advance(self, t: float, dt: float, substeps: int, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        h = dt / substeps
        for s in range(substeps):
            ts = t + s * h
            k1 = self.deriv(ts, x, u)
            k2 = self.deriv(ts + h / 2, x + h / 2 * k1, u)
            k3 = self.deriv(ts + h / 2, x + h / 2 * k2, u)
            k4 = self.deriv(ts + h, x + h * k3, u)
            x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        return x


class ExamplePlant:
    """The paper's Example 1 (n = 2) or Example 2 (n = 3) plant, integrated in C."""

    KINDS = {"example1": lib.FC_PLANT_EXAMPLE1, "example2": lib.FC_PLANT_EXAMPLE2}

    def __init__(self, model: str, n_agents: int, disturbance_amplitude: float, disturbance_omega: float):
        if model not in self.KINDS:
            raise ValueError(f"plant model must be one of {sorted(self.KINDS)}, got {model!r}")
        self._p = ffi.new("fc_plant *")
        self._p.kind = self.KINDS[model]
        self._p.dist_amplitude = float(disturbance_amplitude)
        self._p.dist_omega = float(disturbance_omega)
        self.order = lib.fc_plant_order(self._p.kind)
        self.n_agents = int(n_agents)
        self._work = np.empty(4 * self.n_agents * self.order)
        self._work_c = ffi.from_buffer("fc_real[]", self._work)

    def deriv(self, t: float, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        x = np.ascontiguousarray(x, dtype=np.float64)
        dx = np.empty_like(x)
        check(lib.fc_plant_deriv(self._p, self.n_agents, t, ffi.from_buffer("fc_real[]", x),
                                 ffi.from_buffer("fc_real[]", np.ascontiguousarray(u, dtype=np.float64)),
                                 ffi.from_buffer("fc_real[]", dx)), "plant")
        return dx

    def advance_inplace(self, t: float, dt: float, substeps: int, x_c, u_c) -> int:
        """x_c, u_c: cffi buffers of contiguous float64 arrays. Returns the status."""
        return lib.fc_plant_rk4(self._p, self.n_agents, t, dt, substeps, x_c, u_c, self._work_c)

    def advance(self, t: float, dt: float, substeps: int, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        x = np.array(x, dtype=np.float64, order="C")
        u = np.ascontiguousarray(u, dtype=np.float64)
        check(self.advance_inplace(t, dt, substeps, ffi.from_buffer("fc_real[]", x),
                                   ffi.from_buffer("fc_real[]", u)), "plant")
        return x
