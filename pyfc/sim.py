"""Fixed-step closed loop: sample, control (C, all agents), hold q(u), integrate (RK4).

With a C plant (example1, example2, strict-feedback from expressions) the whole
loop runs in C (pyfc/_sim.c), a chunk of ticks per call; with a plant of Python
callables the ticks are driven from Python. Both make the same calls in the same
order: the results are the same bit for bit (tests/test_sim.py).

real: the controllers' arithmetic, "float64" (pyfc._core) or "float32"
(pyfc._core_f32, the firmware's). The plant is integrated in double either way;
each tick the controllers get its states rounded to their arithmetic and the
plant gets q(u) back, as a deployed float32 controller on a real plant does
(tests/test_real_float32.py: bit for bit `make -C c_core test REAL=float`'s loop)."""
from __future__ import annotations

import math
import sys
import time
from typing import Callable

import numpy as np

from . import _backend
from ._status import message, name
from .network import Controllers
from .plants import is_c_plant
from .record import (JUMP_THRESHOLD, Chunk, Recorder, Result, check_record_every,  # noqa: F401 (re-exported)
                     reference_at_ticks)
from ._arrays import finite, real_array
from .scenario import Scenario, check_period, ticks

ffi, lib = _backend.get("float64").ffi, _backend.get("float64").lib  # status codes: the same in every backend

class Progress:
    """Progress on stderr. mode "bar": a one-line bar, redrawn (a terminal's); "lines": a line at
    every tenth of the run (a CI log's); "none"; "auto": the bar on a terminal, else lines. Either
    shows only once the run has taken a second ("bar") or ten ("lines" in auto), so short runs
    stay silent."""

    MODES = ("auto", "bar", "lines", "none")

    def __init__(self, total: int, enabled: bool | None = None, mode: str = "auto"):
        if mode not in self.MODES:
            raise ValueError(f"progress must be one of {', '.join(self.MODES)}, got {mode!r}")
        self.total, self.start = max(1, total), time.monotonic()
        if enabled is False:
            mode = "none"
        elif mode == "auto":
            mode = "bar" if (enabled or sys.stderr.isatty()) else "lines"
            self.quiet_for = 1.0 if mode == "bar" else 10.0
        else:
            self.quiet_for = 1.0 if mode == "bar" else 0.0
        self.mode = mode
        self.shown = False
        self.tenth = 0  # lines: the last tenth reported

    def __call__(self, k: int) -> None:
        if self.mode == "none":
            return
        elapsed = time.monotonic() - self.start
        if elapsed < self.quiet_for and not self.shown:
            return
        frac = k / self.total
        if self.mode == "lines":
            tenth = int(10 * frac)
            if tenth <= self.tenth:
                return
            self.tenth = tenth
            sys.stderr.write(f"pyfc: {10 * tenth:3d} % ({k} of {self.total} ticks, {elapsed:.1f} s)\n")
        else:
            self.shown = True
            bar = "#" * int(30 * frac)
            sys.stderr.write(f"\r[{bar:<30}] {100 * frac:5.1f}%  {elapsed:5.1f}s")
        sys.stderr.flush()

    def close(self) -> None:
        if self.shown:
            sys.stderr.write("\n")


LOOPS = ("auto", "c", "python")
CHUNKS = 200  # C calls per run: the progress callback's resolution
MAX_CHUNK_TICKS = 4096  # ticks per C call at most: the chunk buffers' size, whatever the horizon


def chunk_ticks(steps: int) -> int:
    """Ticks per chunk: CHUNKS chunks per run, at most MAX_CHUNK_TICKS each."""
    return min(max(1, -(-steps // CHUNKS)), MAX_CHUNK_TICKS)


def simulate(sc: Scenario, quantizer: str | None = None, duration: float | None = None, dt: float | None = None,
             progress: Callable[[int], None] | None = None, loop: str = "auto", record_every: int = 1,
             real: str = "float64") -> Result:
    """Run `sc` for `duration` at control period `dt` (defaults: the scenario's).

    loop: "c" (the whole loop in C; needs a C plant), "python" (one C network
    step per tick driven from Python) or "auto" (C wherever the plant allows).
    record_every: K, the Result keeps the samples at ticks 0, K, 2K, ... and the
    last; its metrics use every tick (pyfc/record.py), so memory does not grow
    with the horizon beyond steps / K samples.
    real: the controllers' arithmetic, "float64" or "float32" (the firmware's); a
    scenario whose state_resolution is "auto" is deployed for it with exact states
    (Scenario.deployed(real)). The record is float64 either way: a float32 run's
    controls and estimates are float32 values, held exactly.
    """
    _backend.check_real(real)
    sc = sc.deployed(real)
    if quantizer is not None:
        sc = sc.with_quantizer(quantizer)
    if loop not in LOOPS:
        raise ValueError(f"loop must be one of {', '.join(LOOPS)}, got {loop!r}")
    record_every = check_record_every(record_every)
    c_plant = is_c_plant(sc.plant)
    if loop == "c" and not c_plant:
        raise ValueError("loop='c' needs a C plant (example1, example2, or strict-feedback from expressions)")
    qkind = sc.configs[0].quantizer.kind
    duration, dt = check_horizon(sc, duration, dt)
    steps = ticks(duration, dt)
    x = real_array(sc.x0, "x0", (sc.n_agents, sc.order))  # the plant's state: double in every backend
    finite(x, "x0")
    ctrl = Controllers(sc.configs, sc.graph, real=real)
    rec = Recorder(scenario=sc.name, quantizer=qkind, dt=dt, steps=steps, x0=x,
                   yr_of=reference_at_ticks(sc.reference, dt), lam0=ctrl.lam(), theta0=ctrl.theta(),
                   rules=rules_of(sc.configs, sc.order), record_every=record_every)
    run = _run_c if (c_plant and loop != "python") else _run_python
    failure = run(sc, ctrl, x, dt, steps, rec, progress)
    if progress is not None:
        progress(steps)
    return rec.finish(failure)


def check_horizon(sc: Scenario, duration=None, dt=None) -> tuple[float, float]:
    """(duration, dt), the scenario's where None, each a finite number > 0; a dt other than the
    scenario's must meet every agent's sampled-loop gain bound (scenario.check_period)."""
    out = []
    for what, v, default in (("duration", duration, sc.duration), ("dt", dt, sc.dt)):
        if v is None:
            v = default
        if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)) \
                or not (math.isfinite(v) and v > 0):
            raise ValueError(f"{what} must be a finite number > 0, got {v!r}")
        out.append(float(v))
    if out[1] != sc.dt:
        check_period(sc, out[1])
    return out[0], out[1]


def rules_of(configs, order: int) -> np.ndarray:
    """(N, n): the fuzzy rules of each agent's step q (0 where it has no basis)."""
    return np.array([[0 if b is None else b.n_rules for b in (c.fls or [None] * order)] for c in configs],
                    dtype=np.int64)


def _failure(t: float, who: int, st: int) -> str:
    where = "plant" if who == -2 else f"agent {who + 1}"
    return f"t = {t:.4g} s, {where}: {message(st)} [{name(st)}]"


def _reference_rows(sc: Scenario, first: int, count: int, dt: float) -> tuple[np.ndarray, int]:
    """y_r derivatives for ticks first..first+count-1, exactly as the Python loop computes
    them; one row (stride 0) when y_r is constant."""
    ref, n = sc.reference, sc.order
    if ref.amplitude == 0.0 or ref.omega == 0.0:
        return np.ascontiguousarray(ref.derivatives(0.0, n)), 0
    return np.ascontiguousarray([ref.derivatives(k * dt, n) for k in range(first, first + count)]), n + 1


def _record_buf(be, a: np.ndarray):
    """A record array (float64 whatever the backend) as a ``double[]`` of backend be."""
    return be.ffi.from_buffer("double[]", a)


class CLoop:
    """pyfc_sim_run bound to a scenario with a C plant and its Controllers (in their
    backend): the buffers one call needs, made once."""

    def __init__(self, sc: Scenario, ctrl: Controllers, dt: float | None = None):
        if not is_c_plant(sc.plant):
            raise ValueError("the C closed loop needs a C plant (example1, example2, or strict-feedback from expressions)")
        N, n = sc.n_agents, sc.order
        self.sc, self.ctrl, self.dt = sc, ctrl, sc.dt if dt is None else float(dt)
        self.be = be = ctrl.backend
        self.plant = sc.plant.c_plant(be)
        self.work = be.array(ctrl.workspace_size + N * n)  # + the controllers' measurement of x
        self.plant_work = np.empty((4 * n + 1) * N)  # fc_plant_real: RK4 and the held q(u)
        self.u, self.qu = be.array(N), be.array(N)
        self._c = [be.buffer(self.work), be.ffi.from_buffer("fc_plant_real[]", self.plant_work),
                   be.buffer(self.u), be.buffer(self.qu)]
        self._done, self._failed = be.ffi.new("long *"), be.ffi.new("int *")

    def state_buffer(self, x: np.ndarray):
        """The plant's state x (N, n), C-contiguous float64, as this loop's ``fc_plant_real[]``."""
        if x.dtype != np.float64 or not x.flags.c_contiguous:
            raise TypeError("the plant's state must be a C-contiguous float64 array")
        return self.be.ffi.from_buffer("fc_plant_real[]", x)

    def run(self, x_c, yr: np.ndarray, stride: int, first: int, count: int, rec=None) -> tuple[int, int, int]:
        """Ticks first..first+count-1 on the state buffer x_c (state_buffer): (status, ticks done,
        failing agent). yr: reference rows (rounded here to the controllers' arithmetic)."""
        sc, ctrl, c, be = self.sc, self.ctrl, self.ctrl._c, self.be
        yr_c = be.buffer(np.ascontiguousarray(yr, dtype=be.dtype))
        work, plant_work, u, qu = self._c
        st = be.lib.pyfc_sim_run(ctrl._agents, sc.n_agents, ctrl.max_slots, c["idx"], c["w"], c["mu"], self.plant,
                                 sc.substeps, x_c, yr_c, stride, self.dt, first, count, work, self.work.size,
                                 plant_work, self.plant_work.size, u, qu, be.ffi.NULL if rec is None else rec,
                                 self._done, self._failed)
        return st, self._done[0], self._failed[0]


def _c_record(be, buf: Chunk):
    """A pyfc_sim_record of backend be onto a chunk's (float64) buffers."""
    rec = be.ffi.new("pyfc_sim_record *")
    rec.x, rec.u, rec.qu = _record_buf(be, buf.x), _record_buf(be, buf.u), _record_buf(be, buf.qu)
    setattr(rec, "lambda", _record_buf(be, buf.lam))  # a Python keyword
    if buf.theta is not None:  # else theta stays 0, as in the Python loop
        rec.theta, rec.rules = _record_buf(be, buf.theta), buf.theta.shape[3]
    return rec


def _run_c(sc, ctrl, x, dt, steps, rec: Recorder, progress):
    loop = CLoop(sc, ctrl, dt)
    chunk = chunk_ticks(steps)
    x_c = loop.state_buffer(x)
    done = 0
    while done < steps:
        count = min(chunk, steps - done)
        yr, stride = _reference_rows(sc, done, count, dt)
        buf = rec.next_chunk(count)
        st, ticks, failed = loop.run(x_c, yr, stride, done, count, _c_record(loop.be, buf))
        rec.commit(ticks)
        done += ticks
        if st != lib.FC_OK:
            return _failure(done * dt, failed, st)
        if progress is not None:
            progress(done)
    return None


def _run_python(sc, ctrl, x, dt, steps, rec: Recorder, progress):
    """The ticks driven from Python, call for call pyfc_sim_run's: the controllers on x rounded
    to their arithmetic (x_meas), the plant in double on q(u) widened (u_held)."""
    N, n, be = sc.n_agents, sc.order, ctrl.backend
    x_meas, yr, u_held = be.array((N, n)), be.array(n + 1), np.empty(N)
    x_meas_c, yr_c = be.buffer(x_meas), be.buffer(yr)
    x_c, u_held_c = ffi.from_buffer("fc_plant_real[]", x), ffi.from_buffer("fc_plant_real[]", u_held)
    fast_plant = is_c_plant(sc.plant)
    every = max(1, steps // CHUNKS)
    chunk = chunk_ticks(steps)
    buf, j = None, 0  # the chunk's buffers, rows filled
    failure = None
    for k in range(steps):
        if buf is None or j == buf.size:
            if buf is not None:
                rec.commit(j)
            buf, j = rec.next_chunk(min(chunk, steps - k)), 0
        t = k * dt
        yr[:] = sc.reference.derivatives(t, n)
        x_meas[:] = x
        st = ctrl.step_c(x_meas_c, yr_c, dt)
        if st != lib.FC_OK:
            failure = _failure(t, ctrl._failed[0], st)
            break
        buf.u[j], buf.qu[j] = ctrl._u, ctrl._qu
        u_held[:] = ctrl._qu
        if fast_plant:
            st = sc.plant.advance_inplace(t, dt, sc.substeps, x_c, u_held_c)
            if st != lib.FC_OK:
                failure = _failure(t, -2, st)
                break
        else:
            x[:] = sc.plant.advance(t, dt, sc.substeps, x, u_held.copy())
            if not np.all(np.isfinite(x)):
                failure = f"t = {t:.4g} s, plant: the state is no longer finite"
                break
        buf.x[j], buf.lam[j] = x, ctrl._lambda_view[:, :n]
        if buf.theta is not None:
            buf.theta[j] = ctrl._theta_view[:, :n, : ctrl.n_rules]
        j += 1
        if progress is not None and k % every == 0:
            progress(k)
    rec.commit(j)
    return failure
