"""Fixed-step closed loop: sample, control (C, all agents), hold q(u), integrate (RK4)."""
from __future__ import annotations

import dataclasses
import sys
import time
from typing import Callable

import numpy as np

from ._core import ffi, lib
from ._status import message, name
from .network import Controllers
from .plants import ExamplePlant
from .scenario import Scenario

JUMP_THRESHOLD = 1e-6  # the paper's Table 1 metric


@dataclasses.dataclass
class Result:
    scenario: str
    quantizer: str
    dt: float
    t: np.ndarray  # (steps+1,)
    x: np.ndarray  # (steps+1, N, n)
    u: np.ndarray  # (steps, N)
    qu: np.ndarray  # (steps, N)
    theta: np.ndarray  # (steps+1, N, n, M)
    lam: np.ndarray  # (steps+1, N, n)
    yr: np.ndarray  # (steps+1,)
    steps: int  # ticks completed
    planned_steps: int
    failure: str | None  # why the run stopped early, or None

    @property
    def bounded(self) -> bool:
        return self.failure is None and bool(np.all(np.isfinite(self.x)))

    def transmitted(self) -> np.ndarray:
        """The signal actually sent: q(u), or u when unquantized."""
        return self.u if self.quantizer == "none" else self.qu

    def metrics(self) -> dict:
        err = np.abs(self.x[:, :, 0] - self.yr[:, None])
        tail_from = int(np.floor(0.9 * self.steps))
        s = self.transmitted()
        jumps = np.count_nonzero(np.abs(np.diff(s, axis=0)) > JUMP_THRESHOLD, axis=0)
        agents = []
        for i in range(self.x.shape[1]):
            agents.append({
                "id": i + 1,
                "final_abs_error": float(err[-1, i]),
                "tail_max_abs_error": float(err[tail_from:, i].max()),
                "jumps": int(jumps[i]),
                "max_abs_u": float(np.abs(self.u[:, i]).max()) if self.steps else 0.0,
            })
        return {"scenario": self.scenario, "quantizer": self.quantizer, "dt": self.dt, "steps": self.steps,
                "agents": agents, "total_jumps": int(jumps.sum()), "bounded": self.bounded}


class Progress:
    """A one-line stderr progress bar, shown only after a second on a terminal."""

    def __init__(self, total: int, enabled: bool | None = None):
        self.total, self.start = total, time.monotonic()
        self.enabled = sys.stderr.isatty() if enabled is None else enabled
        self.shown = False

    def __call__(self, k: int) -> None:
        if not self.enabled:
            return
        elapsed = time.monotonic() - self.start
        if elapsed < 1.0 and not self.shown:
            return
        self.shown = True
        frac = k / self.total
        bar = "#" * int(30 * frac)
        sys.stderr.write(f"\r[{bar:<30}] {100 * frac:5.1f}%  {elapsed:5.1f}s")
        sys.stderr.flush()

    def close(self) -> None:
        if self.shown:
            sys.stderr.write("\n")


def simulate(sc: Scenario, quantizer: str | None = None, duration: float | None = None, dt: float | None = None,
             progress: Callable[[int], None] | None = None) -> Result:
    if quantizer is not None:
        sc = sc.with_quantizer(quantizer)
    qkind = sc.configs[0].quantizer.kind
    duration = sc.duration if duration is None else float(duration)
    dt = sc.dt if dt is None else float(dt)
    if not (dt > 0) or not (duration > 0):
        raise ValueError("duration and dt must be > 0")
    steps = int(round(duration / dt))
    if steps < 1:
        raise ValueError(f"duration ({duration} s) must be at least one control period dt ({dt} s)")
    N, n = sc.n_agents, sc.order
    ctrl = Controllers(sc.configs, sc.graph)
    M = max(ctrl.n_rules, 1)
    x = np.array(sc.x0, dtype=np.float64, order="C")
    X = np.full((steps + 1, N, n), np.nan)
    U = np.full((steps, N), np.nan)
    QU = np.full((steps, N), np.nan)
    TH = np.zeros((steps + 1, N, n, M))
    LAM = np.zeros((steps + 1, N, n))
    T = np.arange(steps + 1) * dt
    YR = sc.reference.value(T)
    X[0], LAM[0] = x, ctrl.lam()
    TH[0, :, :, : ctrl.n_rules] = ctrl.theta()
    yr = np.empty(n + 1)
    x_c, yr_c = ffi.from_buffer("fc_real[]", x), ffi.from_buffer("fc_real[]", yr)
    qu_c = ctrl._c["qu"]
    fast_plant = isinstance(sc.plant, ExamplePlant)
    failure = None
    done = 0
    every = max(1, steps // 200)
    for k in range(steps):
        t = k * dt
        yr[:] = sc.reference.derivatives(t, n)
        st = ctrl.step_c(x_c, yr_c, dt)
        if st != lib.FC_OK:
            failure = f"t = {t:.4g} s, agent {ctrl._failed[0] + 1}: {message(st)} [{name(st)}]"
            break
        U[k], QU[k] = ctrl._u, ctrl._qu
        if fast_plant:
            st = sc.plant.advance_inplace(t, dt, sc.substeps, x_c, qu_c)
            if st != lib.FC_OK:
                failure = f"t = {t:.4g} s, plant: {message(st)} [{name(st)}]"
                break
        else:
            x[:] = sc.plant.advance(t, dt, sc.substeps, x, ctrl._qu.copy())
            if not np.all(np.isfinite(x)):
                failure = f"t = {t:.4g} s, plant: the state is no longer finite"
                break
        X[k + 1], LAM[k + 1] = x, ctrl._lambda_view[:, :n]
        if ctrl.n_rules:
            TH[k + 1, :, :, : ctrl.n_rules] = ctrl._theta_view[:, :n, : ctrl.n_rules]
        done = k + 1
        if progress is not None and k % every == 0:
            progress(k)
    if progress is not None:
        progress(steps)
    cut = done
    return Result(sc.name, qkind, dt, T[: cut + 1], X[: cut + 1], U[:cut], QU[:cut], TH[: cut + 1],
                  LAM[: cut + 1], YR[: cut + 1], cut, steps, failure)
