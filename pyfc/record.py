"""The record of a run, streamed: metrics over every tick, every K-th sample kept.

Every loop (pyfc.sim's C and Python loops, the virtual bus of
pyfc.can.inprocess, the SIL's collected records) hands its ticks to one
Recorder, a chunk at a time. From each chunk the Recorder updates the metrics
with numpy and keeps the samples at ticks 0, K, 2K, ... plus the last one. A
run then needs O(chunk + steps / K) memory whatever its horizon, and its
metrics depend neither on K nor on the loop that made the ticks.

The metrics (docs/output.md), per agent i, s the transmitted control (q(u), or u
when unquantized), d the ticks completed:
  final_abs_error     |y_i - y_r| after tick d
  tail_max_abs_error  max |y_i - y_r| over the tail window
  jumps               ticks k in 1..d-1 with |s_k - s_(k-1)| > 1e-6 (the paper's Table 1 count)
  steady_jumps_per_s  the jumps at ticks in the tail window / the window's duration
  max_abs_u           max |u_i| over every tick
  drift_per_1e4_s     per estimate v (lambda_q, |theta_q|): the least-squares slope of v over
                      ticks h..d (every tick; the recorded samples for a run that stopped
                      early), times 1e4 s
The tail window is ticks w..d and h is the middle tick: w = floor(0.9 d) and
h = floor(d / 2) for a completed run, whatever K. A run that stopped early has
its d known only at the end, so there w and h are rounded down to the record
grid (multiples of K), which is exact for K = 1.
"""
from __future__ import annotations

import copy
import dataclasses
import math
import numbers
import os
from typing import Callable

import numpy as np

JUMP_THRESHOLD = 1e-6  # the paper's Table 1 metric
TAIL_FRACTION = 0.9  # the tail window starts at floor(0.9 d)
DRIFT_SECONDS = 1e4  # drift is reported per 10^4 s
STAGE_TICKS = 4096  # ticks per metrics update (and staging buffer) at most, whatever the horizon


def check_record_every(record_every) -> int:
    """K as an int >= 1, or a TypeError / ValueError naming the parameter."""
    if isinstance(record_every, bool) or not isinstance(record_every, numbers.Integral):
        raise TypeError(f"record_every must be an integer >= 1, got {record_every!r}")
    if record_every < 1:
        raise ValueError(f"record_every must be an integer >= 1, got {record_every}")
    return int(record_every)


class RunTooLarge(ValueError):
    """A run whose record cannot fit in this machine's memory (refused before anything is allocated)."""


def available_memory() -> int:
    """Bytes the run may use: MemAvailable (Linux), else the physical memory."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return 1 << 62  # unknown: let numpy decide


def _bytes(v: float) -> str:
    for unit, size in (("TiB", 2.0**40), ("GiB", 2.0**30), ("MiB", 2.0**20), ("KiB", 2.0**10)):
        if v >= size:
            return f"{v / size:.3g} {unit}"
    return f"{v:.0f} B"


def record_bytes(steps: int, N: int, n: int, K: int = 1, rules: int = 0, basis_steps: int = 0) -> int:
    """What a Recorder of this run allocates and touches, in bytes (8 per value): per kept row the
    state, lambda, theta where a step has a basis, y_r and the controls; per block of K ticks its
    early-stop metrics."""
    rows = steps // K + 2
    th = N * rules * (basis_steps if K > 1 else n) if basis_steps else 0
    per_row = N * n * 2 + th + 1 + 2 * N
    return 8 * (rows * per_row + (2 * N * (steps // K + 1) if K > 1 else 0)) + 8 * STAGE_TICKS * (per_row + N)


def check_memory(steps: int, N: int, n: int, K: int = 1, rules: int = 0, basis_steps: int = 0,
                 available: int | None = None) -> None:
    """RunTooLarge, with the figure and the fix, if the record of this run cannot fit."""
    need = record_bytes(steps, N, n, K, rules, basis_steps)
    have = available_memory() if available is None else available
    if need <= have:
        return
    per_row = record_bytes(steps, N, n, K, rules, basis_steps) / max(steps // K + 2, 1)
    k_fit = max(K + 1, math.ceil(steps / max(have / (per_row * 1.25) - 2, 1.0)))
    k_text = f"--record-every {k_fit} or more fits" if k_fit < steps else "no --record-every fits"
    raise RunTooLarge(f"the record of {steps:.4g} ticks ({N} agents, every {'' if K == 1 else f'{K}-th '}sample "
                      f"kept) needs about {_bytes(need)}, more than the {_bytes(have)} available: keep fewer "
                      f"samples ({k_text}; record_every in the API) or shorten the run (--duration, a larger --dt)")


def reference_at_ticks(reference, dt: float) -> Callable[[np.ndarray], np.ndarray]:
    """A Recorder's yr_of for a pyfc Reference: y_r at integer ticks, reference.value(ticks * dt)
    (a constant y_r without evaluating the sine at every tick)."""
    if reference.amplitude == 0.0:  # offset + 0 sin(...): the same value at every t
        value = float(reference.value(0.0))
        return lambda ticks: np.full(len(ticks), value)
    return lambda ticks: reference.value(ticks * dt)


def _num(v) -> float | None:
    """A JSON-safe number: None where the value is not finite."""
    v = float(v)
    return v if math.isfinite(v) else None


def _theta_norm(theta: np.ndarray) -> np.ndarray:
    """|theta_{i,q}| (Euclidean, over the rules) of a (N, n, M) row."""
    return np.sqrt(np.sum(np.square(theta, dtype=np.float64), axis=-1))


@dataclasses.dataclass
class Result:
    """A run's record (every record_every-th sample plus the last) and its streamed metrics."""

    scenario: str
    quantizer: str
    dt: float
    t: np.ndarray  # (rows,) times of the state rows: ticks 0, K, 2K, ... and the last
    x: np.ndarray  # (rows, N, n)
    u: np.ndarray  # (control rows, N): ticks 0, K, 2K, ... < steps and the last (see t_u)
    qu: np.ndarray  # (control rows, N)
    theta: np.ndarray  # (rows, N, n, M)
    lam: np.ndarray  # (rows, N, n)
    yr: np.ndarray  # (rows,)
    steps: int  # ticks completed
    planned_steps: int
    failure: str | None  # why the run stopped early, or None
    record_every: int = 1
    summary: dict | None = None  # the metrics over every tick (a Recorder's); None: from the arrays

    @property
    def bounded(self) -> bool:
        if self.summary is not None:
            return self.summary["bounded"]
        return self.failure is None and bool(np.all(np.isfinite(self.x)))

    @property
    def t_u(self) -> np.ndarray:
        """The times of the u / qu rows (u[j] is held from t_u[j] for one control period)."""
        if self.record_every == 1:
            return self.t[: len(self.u)]
        return control_ticks(self.steps, self.record_every) * self.dt

    def transmitted(self) -> np.ndarray:
        """The signal actually sent: q(u), or u when unquantized."""
        return self.u if self.quantizer == "none" else self.qu

    def metrics(self) -> dict:
        if self.summary is None:
            self.summary = self._stream_arrays()
        return copy.deepcopy(self.summary)

    def to_dataframe(self) -> "pandas.DataFrame":  # noqa: F821 (pandas: an optional dependency)
        """The record as a pandas DataFrame (``pip install 'pyfc[pandas]'``), one row per recorded
        tick and agent, indexed by (``t``, ``agent``), agents numbered from 1: the states ``x1`` ..
        ``xn`` (``y`` = ``x1``), ``yr``, the estimates ``lambda1`` .. ``lambdan``, and the controls
        ``u`` and ``qu`` applied from t on (NaN at the last tick, after which none is computed).

        Raises:
            ImportError: pandas is not installed (a one-line hint how to install it).
        """
        try:
            import pandas as pd
        except ImportError:
            raise ImportError("Result.to_dataframe() needs pandas: pip install 'pyfc[pandas]' "
                              "(or pip install pandas)") from None
        rows, N, n = self.x.shape
        agents = np.arange(1, N + 1)
        states = {f"x{k + 1}": self.x[:, :, k].ravel() for k in range(n)}
        states["yr"] = np.repeat(self.yr, N)
        states.update({f"lambda{k + 1}": self.lam[:, :, k].ravel() for k in range(n)})
        index = pd.MultiIndex.from_arrays([np.repeat(self.t, N), np.tile(agents, rows)], names=["t", "agent"])
        frame = pd.DataFrame(states, index=index)
        cu = len(self.u)
        controls = pd.DataFrame({"u": self.u.ravel(), "qu": self.qu.ravel()},
                                index=pd.MultiIndex.from_arrays([np.repeat(self.t_u[:cu], N), np.tile(agents, cu)],
                                                                names=["t", "agent"]))
        return frame.join(controls, how="outer").sort_index()

    def _stream_arrays(self) -> dict:
        """The metrics of a Result built from full arrays (no Recorder ran): stream them through one.
        A step whose theta stays 0 throughout counts as one without a basis (no theta drift)."""
        if self.record_every != 1:
            raise ValueError("the metrics of a decimated record come from its run (Result.summary)")
        rules = np.where(np.any(self.theta != 0, axis=(0, 3)), self.theta.shape[3], 0)
        rec = Recorder(scenario=self.scenario, quantizer=self.quantizer, dt=self.dt, steps=self.planned_steps,
                       x0=self.x[0], yr_of=lambda ticks: self.yr[ticks], lam0=self.lam[0], theta0=self.theta[0],
                       rules=rules)
        d = self.steps
        rec.add(self.x[1: d + 1], self.u[:d], self.qu[:d], self.theta[1: d + 1], self.lam[1: d + 1])
        return rec.summary(self.failure)


def state_ticks(done: int, K: int) -> np.ndarray:
    """The ticks of the recorded state rows of a run of `done` ticks: 0, K, 2K, ... and `done`."""
    t = np.arange(0, done + 1, K)
    return t if done % K == 0 else np.append(t, done)


def control_ticks(done: int, K: int) -> np.ndarray:
    """The ticks of the recorded control rows: 0, K, 2K, ... < done, and done - 1."""
    if done < 1:
        return np.arange(0)
    t = np.arange(0, done, K)
    return t if (done - 1) % K == 0 else np.append(t, done - 1)


@dataclasses.dataclass
class Chunk:
    """Buffers for up to `size` ticks (Recorder.next_chunk), filled by a loop, then committed.
    Row j is tick first + j: the control it applied (u, qu) and the state and the
    estimates after it (x, theta, lam). theta is None where no agent has a basis, theta
    and lam where the loop does not see the estimates."""

    x: np.ndarray  # (size, N, n)
    u: np.ndarray  # (size, N)
    qu: np.ndarray  # (size, N)
    theta: np.ndarray | None  # (size, N, n, M)
    lam: np.ndarray | None  # (size, N, n)

    @property
    def size(self) -> int:
        return self.x.shape[0]


class Recorder:
    """The one consumer of a run's ticks: streamed metrics plus a record of every K-th sample.

    x0 (N, n): the state the first tick samples; yr_of(ticks) -> y_r at those ticks (an int
    array); lam0 (N, n) and theta0 (N, n, M): the estimates before the first tick (None: the
    loop does not see them; then lam and theta are recorded as zeros and drift is null);
    rules (N, n): the fuzzy rules of each agent's step q (0: no basis, so no theta drift).
    """

    def __init__(self, *, scenario: str, quantizer: str, dt: float, steps: int, x0, yr_of: Callable,
                 lam0=None, theta0=None, rules=None, record_every: int = 1, dtype=np.float64):
        K = self.K = check_record_every(record_every)
        steps = int(steps)
        if steps < 1:
            raise ValueError(f"steps must be >= 1, got {steps}")
        x0 = np.asarray(x0)
        N, n = x0.shape
        self.rules = np.zeros((N, n), dtype=np.int64) if rules is None else np.asarray(rules, dtype=np.int64)
        if self.rules.shape != (N, n):
            raise ValueError(f"rules must have shape {(N, n)}, got {self.rules.shape}")
        M = max(int(self.rules.max(initial=0)), 1)
        if lam0 is not None and self.rules.max(initial=0) > 0:
            check_memory(steps, N, n, K, M, int(np.count_nonzero(self.rules.max(axis=0) > 0)))
        else:
            check_memory(steps, N, n, K)
        self.scenario, self.quantizer, self.dt, self.steps = scenario, quantizer, float(dt), steps
        self.N, self.n, self.M, self.dtype = N, n, M, dtype
        self.estimates = lam0 is not None
        self.has_theta = self.estimates and bool(self.rules.max(initial=0) > 0)
        self.yr_of = yr_of
        # the record: rows at ticks 0, K, 2K, ... and one spare row for the last tick
        rows, crows = steps // K + 2, (steps - 1) // K + 2
        self.X = np.empty((rows, N, n), dtype)
        self.YR = np.empty(rows)
        self.LAM = (np.empty if self.estimates else np.zeros)((rows, N, n), dtype)
        # theta: with K > 1, stored step-major and written only where a step has a basis, so that
        # the zeros of the steps without one are never touched (calloc'd pages stay unmapped: a
        # day of order4-ring, one basis step of four, keeps a quarter of theta's pages); the
        # record's view has the usual (rows, N, n, M) shape. With K = 1 the loop writes the
        # record's own rows, in its contiguous layout.
        self.th_steps = np.flatnonzero(self.rules.max(axis=0) > 0)
        if K > 1:
            self.TH = np.moveaxis(np.zeros((n, rows, N, M), dtype), 0, 2)
        else:
            self.TH = (np.empty if self.has_theta else np.zeros)((rows, N, n, M), dtype)
        self.U, self.QU = np.empty((crows, N), dtype), np.empty((crows, N), dtype)
        self.X[0], self.YR[0] = x0, self.yr_of(np.zeros(1, dtype=np.int64))[0]
        if self.estimates:
            self.LAM[0] = lam0
            if self.has_theta:
                self._put_theta(0, np.asarray(theta0)[None])
        err0 = np.abs(self.X[0, :, 0] - self.YR[0])
        # the metrics, streamed
        self.done = 0
        self.finite = bool(np.all(np.isfinite(self.X[0])))
        self.err_last = err0
        self.jumps = np.zeros(N, dtype=np.int64)
        self.umax = np.full(N, -np.inf)
        self.prev_s: np.ndarray | None = None
        self.tail_from = int(np.floor(TAIL_FRACTION * steps))  # of the completed run
        self.tail_err = err0.copy() if self.tail_from == 0 else np.full(N, -np.inf)
        self.tail_jumps = np.zeros(N, dtype=np.int64)
        self.half = steps // 2
        self.half_est = None  # (lambda, |theta|) after tick `half`
        # the drift's least-squares line over ticks half..steps: count, sum tau, sum tau^2, then the
        # sums of v and of tau v for lambda and |theta| (tau = (tick - half) dt, v less its value at half)
        self.ls: list = [0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
        if self.estimates and self.half == 0:
            self.half_est = (self.LAM[0].astype(np.float64), _theta_norm(self.TH[0]))
        # per agent and block of K ticks (block b: ticks bK .. bK+K-1), for a run that stops early;
        # with K = 1 the record holds every tick already
        if K > 1:
            blocks = steps // K + 1
            self.blk_err = np.full((N, blocks), -np.inf)
            self.blk_err[:, 0] = err0
            self.blk_jumps = np.zeros((N, blocks), dtype=np.int64)
        self.last: dict | None = None
        self.stage_ticks = min(STAGE_TICKS, steps)
        self._stage: Chunk | None = None  # next_chunk's buffers (K > 1), consumed when full
        self._pending = 0  # rows of the last next_chunk, not yet committed
        self.consumed = 0  # ticks the metrics have seen (<= done)

    # -- feeding --------------------------------------------------------------
    def next_chunk(self, count: int) -> Chunk:
        """Buffers for the next `count` ticks, in this record's layout: fill rows 0..c-1, then
        commit(c). With K = 1 they are the record's own rows (nothing is copied twice), else
        rows of a staging buffer. The metrics are updated a staging buffer's worth of ticks
        (STAGE_TICKS) at a time, so small chunks (the progress bar's) cost little."""
        first, N, n, M, dt = self.done, self.N, self.n, self.M, self.dtype
        if count < 1 or first + count > self.steps:
            raise ValueError(f"count must be in 1..{self.steps - first} (the ticks left), got {count}")
        if first - self.consumed + count > self.stage_ticks:
            self._consume_pending()
            self.stage_ticks = max(self.stage_ticks, count)
        self._pending = count
        if self.K == 1:
            r, c = slice(first + 1, first + 1 + count), slice(first, first + count)
            return Chunk(self.X[r], self.U[c], self.QU[c], self.TH[r] if self.has_theta else None,
                         self.LAM[r] if self.estimates else None)
        b = self._stage
        if b is None or b.size < self.stage_ticks:
            b = self._stage = Chunk(np.empty((self.stage_ticks, N, n), dt), np.empty((self.stage_ticks, N), dt),
                                    np.empty((self.stage_ticks, N), dt),
                                    np.empty((self.stage_ticks, N, n, M), dt) if self.has_theta else None,
                                    np.empty((self.stage_ticks, N, n), dt) if self.estimates else None)
        o = slice(first - self.consumed, first - self.consumed + count)
        return Chunk(b.x[o], b.u[o], b.qu[o], None if b.theta is None else b.theta[o],
                     None if b.lam is None else b.lam[o])

    def commit(self, count: int) -> None:
        """The first `count` rows of the buffers from the last next_chunk are the run's next ticks."""
        if not 0 <= count <= self._pending:
            raise ValueError(f"commit takes at most the {self._pending} rows of the last next_chunk, got {count}")
        self._pending = 0
        self.done += count

    def _consume_pending(self) -> None:
        """Update the metrics (and the record, K > 1) with the ticks committed since the last time."""
        a, d = self.consumed, self.done
        if d == a:
            return
        if self.K == 1:  # the ticks are in the record already
            r, c = slice(a + 1, d + 1), slice(a, d)
            self._consume(self.X[r], self.U[c], self.QU[c], self.TH[r] if self.has_theta else None,
                          self.LAM[r] if self.estimates else None, True)
        else:
            b, c = self._stage, d - a
            self._consume(b.x[:c], b.u[:c], b.qu[:c], None if b.theta is None else b.theta[:c],
                          None if b.lam is None else b.lam[:c], False)

    def add(self, x, u, qu, theta=None, lam=None) -> None:
        """The next len(x) ticks: x (c, N, n) the states after them, u, qu (c, N) their controls,
        theta (c, N, n, M) and lam (c, N, n) the estimates after them."""
        if self.done + len(x) > self.steps:
            raise ValueError(f"more ticks than planned: {self.done + len(x)} > {self.steps}")
        self._consume_pending()
        self.done += len(x)
        self._consume(np.asarray(x), np.asarray(u), np.asarray(qu), theta, lam, False)

    def _put_theta(self, row: int, theta: np.ndarray) -> None:
        """theta (m, N, n, M) into the record's rows row.., the steps with a basis only (K > 1)."""
        if self.K == 1:
            self.TH[row: row + len(theta)] = theta
            return
        for q in self.th_steps:
            self.TH[row: row + len(theta), :, q] = theta[:, :, q]

    def _consume(self, x, u, qu, theta, lam, in_place: bool) -> None:
        """Ticks consumed + 1 .. consumed + len(x) into the metrics, and into the record unless in_place."""
        c = len(x)
        if c == 0:
            return
        first, K = self.consumed, self.K
        if self.estimates and lam is None:
            raise ValueError("this record keeps the estimates: lam is required")
        rows = np.arange(first + 1, first + c + 1)  # the state rows of this chunk
        yr = np.asarray(self.yr_of(rows), dtype=np.float64)
        # per agent along the last axis, contiguous: numpy reduces (N, c) far faster than (c, N)
        err = np.abs(_agents_first(x[:, :, 0]) - yr)
        s = _agents_first(u if self.quantizer == "none" else qu)
        jump = np.empty((self.N, c), dtype=bool)
        jump[:, 1:] = np.abs(s[:, 1:] - s[:, :-1]) > JUMP_THRESHOLD
        jump[:, 0] = np.abs(s[:, 0] - self.prev_s) > JUMP_THRESHOLD if first > 0 else False
        # every tick
        self.jumps += jump.sum(axis=1)
        self.umax = np.maximum(self.umax, np.max(np.abs(_agents_first(u)), axis=1))
        self.finite = self.finite and bool(np.all(np.isfinite(x)))
        self.err_last = err[:, -1].copy()
        self.prev_s = s[:, -1].copy()
        # the completed run's tail: control ticks k >= tail_from, state rows r >= tail_from
        a = self.tail_from - first
        if a < c:
            self.tail_jumps += jump[:, max(a, 0):].sum(axis=1)
        if a <= c:
            self.tail_err = np.maximum(self.tail_err, np.max(err[:, max(a - 1, 0):], axis=1))
        if K > 1:
            _blocks(self.blk_err, err, first + 1, K, np.maximum)
            _blocks(self.blk_jumps, jump.astype(np.int64), first, K, np.add)
        h = self.half - first - 1
        if self.estimates and 0 <= h < c:
            self.half_est = (np.array(lam[h], dtype=np.float64),
                             _theta_norm(theta[h]) if theta is not None else np.zeros((self.N, self.n)))
        if self.estimates and h < c and self.half_est is not None:  # the drift's line fit, every tick >= half
            j = max(h, 0)
            tau = (np.arange(first + 1 + j, first + 1 + c) - self.half) * self.dt
            vals = (np.asarray(lam[j:], dtype=np.float64) - self.half_est[0],
                    (_theta_norm(theta[j:]) if theta is not None else np.zeros((c - j, self.N, self.n)))
                    - self.half_est[1])
            self.ls[0] += tau.size
            self.ls[1] += tau.sum()
            self.ls[2] += np.dot(tau, tau)
            for k, v in enumerate(vals):
                self.ls[3 + k] = self.ls[3 + k] + v.sum(axis=0)
                self.ls[5 + k] = self.ls[5 + k] + np.tensordot(tau, v, axes=(0, 0))
        # the record: state rows at multiples of K, control rows at multiples of K
        if in_place:  # K = 1 and the loop wrote the record's own rows; y_r is ours
            self.YR[first + 1: first + 1 + c] = yr
        j0 = (-(first + 1)) % K
        if j0 < c and not in_place:
            sl, d0 = slice(j0, c, K), (first + 1 + j0) // K
            m = len(range(j0, c, K))
            self.X[d0: d0 + m], self.YR[d0: d0 + m] = x[sl], yr[sl]
            if self.estimates:
                self.LAM[d0: d0 + m] = lam[sl]
                if theta is not None:
                    self._put_theta(d0, theta[sl])
        j0 = (-first) % K
        if j0 < c and not in_place:
            sl, d0 = slice(j0, c, K), (first + j0) // K
            m = len(range(j0, c, K))
            self.U[d0: d0 + m], self.QU[d0: d0 + m] = u[sl], qu[sl]
        if K > 1:  # the last rows, kept for finish when they are off the grid
            self.last = {"x": np.array(x[-1]), "yr": yr[-1], "u": np.array(u[-1]), "qu": np.array(qu[-1]),
                         "lam": None if lam is None else np.array(lam[-1]),
                         "theta": None if theta is None else np.array(theta[-1])}
        self.consumed += c

    # -- results --------------------------------------------------------------
    def finish(self, failure: str | None = None) -> Result:
        """The Result of the ticks fed so far; `failure` says why the run stopped early (or None)."""
        self._consume_pending()
        d, K = self.done, self.K
        ns = d // K + 1
        if d % K:  # the last state, off the grid
            self.X[ns], self.YR[ns] = self.last["x"], self.last["yr"]
            if self.estimates:
                self.LAM[ns] = self.last["lam"]
                if self.last["theta"] is not None:
                    self._put_theta(ns, self.last["theta"][None])
            ns += 1
        nc = (d - 1) // K + 1 if d >= 1 else 0
        if d >= 1 and (d - 1) % K:
            self.U[nc], self.QU[nc] = self.last["u"], self.last["qu"]
            nc += 1
        return Result(self.scenario, self.quantizer, self.dt, state_ticks(d, K) * self.dt, self.X[:ns],
                      self.U[:nc], self.QU[:nc], self.TH[:ns], self.LAM[:ns], self.YR[:ns], d, self.steps, failure,
                      K, self.summary(failure))

    def summary(self, failure: str | None = None) -> dict:
        """The metrics (JSON-ready: null where a value is undefined or not finite)."""
        self._consume_pending()
        d, K, dt, N = self.done, self.K, self.dt, self.N
        if d == self.steps:  # completed: the windows of today's full-array metrics
            w, tail_err, tail_jumps = self.tail_from, self.tail_err, self.tail_jumps
            h, half_est = self.half, self.half_est
        else:  # stopped early: the windows start on the record grid
            b0 = int(np.floor(TAIL_FRACTION * d)) // K
            w = b0 * K
            if K == 1:  # every sample: the full-array formulas
                tail_err = np.max(np.abs(self.X[w: d + 1, :, 0] - self.YR[w: d + 1, None]), axis=0)
                s = self.U if self.quantizer == "none" else self.QU
                tail_jumps = np.count_nonzero(np.abs(np.diff(s[max(w - 1, 0): d], axis=0)) > JUMP_THRESHOLD, axis=0)
            else:
                tail_err = np.max(self.blk_err[:, b0: d // K + 1], axis=1)
                tail_jumps = np.sum(self.blk_jumps[:, b0: d // K + 1], axis=1)
            h = (d // 2) // K * K
            half_est = (self.LAM[h // K].astype(np.float64), _theta_norm(self.TH[h // K])) if self.estimates else None
        span = (d - w) * dt
        steady = [tail_jumps[i] / span if span > 0 else None for i in range(N)]
        drift = [None] * N
        if self.estimates and d > h and half_est is not None:
            slopes = self._streamed_slopes() if d == self.steps else self._drift_slopes(h)
            lam_d, th_d = (slope * DRIFT_SECONDS for slope in slopes)
            drift = [{"lambda": [_num(v) for v in lam_d[i]],
                      "theta_norm": [_num(th_d[i, q]) if self.rules[i, q] > 0 else None for q in range(self.n)]}
                     for i in range(N)]
        agents = []
        for i in range(N):
            agents.append({
                "id": i + 1,
                "final_abs_error": _num(self.err_last[i]),
                "tail_max_abs_error": _num(tail_err[i]),
                "jumps": int(self.jumps[i]),
                "max_abs_u": _num(self.umax[i]) if d else 0.0,
                "steady_jumps_per_s": None if steady[i] is None else _num(steady[i]),
                "drift_per_1e4_s": drift[i],
            })
        return {"scenario": self.scenario, "quantizer": self.quantizer, "dt": dt, "steps": d, "agents": agents,
                "total_jumps": int(self.jumps.sum()), "bounded": failure is None and self.finite,
                "steady_jumps_per_s": _num(tail_jumps.sum() / span) if span > 0 else None,
                "tail_window_s": [w * dt, d * dt],
                "drift_window_s": [h * dt, d * dt] if drift[0] is not None else None}

    def _streamed_slopes(self) -> tuple[np.ndarray, np.ndarray]:
        """The least-squares slope (per second) of lambda and |theta| over every tick of the
        second half: a steady drift shows as its rate, while an estimate that only oscillates
        (theta following a periodic disturbance) shows as ~0, which the difference of two
        samples would not."""
        n, st, stt, sv_l, sv_t, stv_l, stv_t = self.ls
        denom = n * stt - st * st
        return tuple((n * stv - st * sv) / denom for sv, stv in ((sv_l, stv_l), (sv_t, stv_t)))

    def _drift_slopes(self, h: int) -> tuple[np.ndarray, np.ndarray]:
        """The same slopes for a run that stopped early, over the recorded samples from tick h
        to the last (every tick for K = 1)."""
        d, K = self.done, self.K
        ticks = state_ticks(d, K)
        rows = np.flatnonzero((ticks >= h) & (ticks < d))
        end = self._end_estimates()
        t = np.append(ticks[rows], d) * self.dt
        lam = np.concatenate([self.LAM[rows].astype(np.float64), end[0][None]])
        th = np.concatenate([_theta_norm(self.TH[rows]), end[1][None]])
        tc = t - t.mean()
        denom = float(np.dot(tc, tc))
        return tuple(np.tensordot(tc, v - v.mean(axis=0), axes=(0, 0)) / denom for v in (lam, th))

    def _end_estimates(self) -> tuple[np.ndarray, np.ndarray]:
        """(lambda, |theta|) after the last tick."""
        d = self.done
        if d % self.K == 0:  # on the grid: in the record
            return self.LAM[d // self.K].astype(np.float64), _theta_norm(self.TH[d // self.K])
        lam = np.asarray(self.last["lam"], dtype=np.float64)
        th = self.last["theta"]
        return lam, (_theta_norm(th) if th is not None else np.zeros((self.N, self.n)))


def _agents_first(a: np.ndarray) -> np.ndarray:
    """(c, N) -> a contiguous (N, c) copy."""
    return np.ascontiguousarray(a.T)


def _blocks(acc: np.ndarray, values: np.ndarray, start: int, K: int, ufunc) -> None:
    """acc[:, b] = ufunc(acc[:, b], ufunc over the values of block b); values (N, c), column j
    at index start + j, block b: indices bK .. bK + K - 1."""
    c = values.shape[1]
    starts = np.arange((-start) % K, c, K)
    if starts.size == 0 or starts[0] != 0:
        starts = np.concatenate(([0], starts))
    ids = (start + starts) // K
    acc[:, ids] = ufunc(acc[:, ids], ufunc.reduceat(values, starts, axis=1))
