"""What an agent knows of its neighbours: the last valid state, its age, lost or alive.

A state is valid when every part of one tick has arrived with a good CRC from
a configured neighbour ID. A frame whose tick is not newer than the last
accepted one (a replay or a duplicate) is counted as stale and never taken as
fresh. A neighbour silent for more than `timeout_ticks` is lost: its weight
drops to 0 until a fresh state arrives again.
"""
from __future__ import annotations

import numpy as np

from .codec import counter_tick


class LinkTable:
    def __init__(self, neighbours: list[int], weights: np.ndarray, order: int, n_parts: int, timeout_ticks: int):
        self.neighbours = list(neighbours)  # agent ids (1-based), slot order
        self.slot = {a: b for b, a in enumerate(self.neighbours)}
        self.weights = np.asarray(weights, dtype=np.float64)
        self.order, self.n_parts, self.timeout = order, n_parts, int(timeout_ticks)
        B = len(self.neighbours)
        self.value = np.zeros((B, order))
        self.tick = np.full(B, -(10**9), dtype=np.int64)  # tick of the last valid state
        self.pending: list[dict[int, dict[int, tuple]]] = [dict() for _ in range(B)]  # tick -> part -> values
        self.lost = np.zeros(B, dtype=bool)  # expected until the timeout says otherwise
        self.counted_lost = np.zeros(B, dtype=bool)
        self.stats = {"accepted": 0, "stale": 0, "lost_events": 0, "recoveries": 0}

    def accept(self, agent: int, part: int, counter: int, values: tuple, now: int) -> None:
        b = self.slot[agent]
        tick = counter_tick(counter, now + 1)  # a neighbour may already be one tick ahead
        if tick <= self.tick[b] or tick < now - 255:
            self.stats["stale"] += 1
            return
        parts = self.pending[b].setdefault(tick, {})
        if part in parts:
            self.stats["stale"] += 1  # a duplicate of a part already held
            return
        parts[part] = values
        self.stats["accepted"] += 1

    def snapshot(self, now: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(x_nb (B, n), a_nb (B,), age (B,)) for the step of tick `now`."""
        for b in range(len(self.neighbours)):
            ready = [t for t, p in self.pending[b].items() if t <= now and len(p) == self.n_parts]
            if ready:
                t = max(ready)
                vals = [v for part in sorted(self.pending[b][t]) for v in self.pending[b][t][part]]
                self.value[b] = vals[: self.order]
                self.tick[b] = t
                for old in [t2 for t2 in self.pending[b] if t2 <= t]:
                    del self.pending[b][old]
            lost = now - self.tick[b] > self.timeout
            if lost and not self.lost[b] and self.tick[b] > -(10**9):  # a neighbour once heard
                self.stats["lost_events"] += 1
                self.counted_lost[b] = True
            if not lost and self.counted_lost[b]:  # a recovery follows a counted loss only
                self.stats["recoveries"] += 1
                self.counted_lost[b] = False
            self.lost[b] = lost
        a = np.where(self.lost, 0.0, self.weights)
        return self.value.copy(), a, now - self.tick

    def has_fresh(self, now: int) -> bool:
        """Every neighbour that is not lost has delivered all parts of tick `now`."""
        for b in range(len(self.neighbours)):
            if self.lost[b] or self.tick[b] >= now:
                continue
            p = self.pending[b].get(now)
            if p is None or len(p) < self.n_parts:
                return False
        return True
