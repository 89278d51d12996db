"""Real-time pacing of the SIL (`pyfc sil --realtime`): the master releases tick k at
t0 + k dt on the wall clock; each agent measures what it got.

The figures are per tick, in milliseconds on time.monotonic(), summarised as
median / 99th percentile / maximum:
  master: release lateness (SYNC(k) sent after t0 + k dt) and overruns (ticks whose
          states were not all on the bus by the next release);
  agent:  SYNC jitter (the interval between two SYNCs minus dt), step latency (from
          SYNC(k) received to the plant advanced), deadline misses (a step that ended
          more than dt after its SYNC, or that a later SYNC overtook) and late-data ticks
          (stepped at the wait budget without every neighbour's fresh state).
"""
from __future__ import annotations

import time

import numpy as np

# the share of a period an agent waits for its neighbours before it steps on what it has
WAIT_SHARE = 0.5


def summary_ms(seconds) -> dict:
    """{"median", "p99", "max"} of a series in s, as ms (None for an empty series)."""
    a = np.asarray([s for s in seconds if s is not None and np.isfinite(s)], dtype=np.float64) * 1e3
    if a.size == 0:
        return {"median": None, "p99": None, "max": None}
    return {"median": float(np.median(a)), "p99": float(np.percentile(a, 99)), "max": float(a.max())}


class Schedule:
    """The master's releases: tick k at t0 + k dt."""

    def __init__(self, dt: float, lead: float = 0.05):
        if not dt > 0:
            raise ValueError(f"dt must be > 0 s for real-time pacing, got {dt}")
        self.dt = float(dt)
        self.t0 = time.monotonic() + lead
        self.lateness: list[float] = []
        self.overruns = 0

    def release(self, k: int) -> None:
        """Sleeps until tick k's release time and records how late it is let go."""
        target = self.t0 + k * self.dt
        while (left := target - time.monotonic()) > 0:
            time.sleep(left)
        self.lateness.append(time.monotonic() - target)

    def end_of(self, k: int) -> float:
        """The monotonic time by which tick k's states must be on the bus: the next release."""
        return self.t0 + (k + 1) * self.dt

    def elapsed(self) -> float:
        return time.monotonic() - self.t0

    def report(self) -> dict:
        return {"period_ms": self.dt * 1e3, "release_lateness_ms": summary_ms(self.lateness),
                "overruns": self.overruns}


class AgentClock:
    """What one agent measures of its ticks."""

    def __init__(self, dt: float):
        self.dt = float(dt)
        self.sync_at: dict[int, float] = {}  # tick -> when its SYNC arrived
        self.latency: list[float] = []
        self.jitter: list[float] = []
        self.misses = 0
        self.late_data = 0
        self._last_sync: tuple[int, float] | None = None

    def synced(self, k: int) -> None:
        now = time.monotonic()
        if k in self.sync_at:
            return
        self.sync_at[k] = now
        if self._last_sync is not None and k > self._last_sync[0]:
            j, t = self._last_sync
            self.jitter.append(abs((now - t) / (k - j) - self.dt))
        self._last_sync = (k, now)

    def wait_budget(self, k: int, wait: float) -> float:
        """The monotonic time until which tick k waits for its neighbours."""
        return self.sync_at[k] + min(wait, WAIT_SHARE * self.dt)

    def stepped(self, k: int, complete: bool, overtaken: bool) -> None:
        t = self.sync_at.pop(k, None)
        if t is None:  # a tick whose SYNC was lost: counted in lost_sync_ticks
            return
        took = time.monotonic() - t
        self.latency.append(took)
        self.late_data += not complete
        self.misses += overtaken or took > self.dt

    def report(self) -> dict:
        return {"deadline_misses": self.misses, "late_data_ticks": self.late_data,
                "sync_jitter_ms": summary_ms(self.jitter), "step_latency_ms": summary_ms(self.latency)}
