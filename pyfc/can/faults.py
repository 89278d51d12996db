"""Faults on an agent's transmissions: loss, delay, duplication, corruption,
silence, and restarts. Seeded per agent, so a run is reproducible."""
from __future__ import annotations

import dataclasses

import can
import numpy as np


@dataclasses.dataclass
class Faults:
    loss: float = 0.0  # probability that a frame is dropped
    delay_ticks: int = 0  # every frame leaves this many ticks late
    duplicate: float = 0.0  # probability that a frame is sent twice
    corrupt: float = 0.0  # probability that one payload bit is flipped
    silent: list = dataclasses.field(default_factory=list)  # [(agent, t_from, t_to)]
    restart: list = dataclasses.field(default_factory=list)  # [(agent, t_at)]
    seed: int = 0

    def validate(self) -> "Faults":
        for name in ("loss", "duplicate", "corrupt"):
            v = getattr(self, name)
            if not (0.0 <= v <= 1.0):
                raise ValueError(f"faults.{name} must be a probability in [0, 1], got {v}")
        if not (isinstance(self.delay_ticks, int) and 0 <= self.delay_ticks <= 100):
            raise ValueError(f"faults.delay_ticks must be an integer in 0..100, got {self.delay_ticks}")
        for s in self.silent:
            if len(s) != 3 or not (s[1] <= s[2]):
                raise ValueError(f"faults.silent entries are (agent, from, to) with from <= to, got {s}")
        for r in self.restart:
            if len(r) != 2:
                raise ValueError(f"faults.restart entries are (agent, at), got {r}")
        return self

    @property
    def active(self) -> bool:
        return bool(self.loss or self.delay_ticks or self.duplicate or self.corrupt or self.silent or self.restart)


class Transmitter:
    """One agent's outgoing frames through its faults, onto its bus."""

    def __init__(self, agent: int, faults: Faults, bus: can.BusABC):
        self.agent, self.f, self.bus = agent, faults, bus
        self.rng = np.random.default_rng([faults.seed, agent])
        self.queue: list[tuple[int, can.Message]] = []
        self.stats = {"sent": 0, "dropped": 0, "duplicated": 0, "corrupted": 0, "silenced": 0}

    def silent_at(self, t: float) -> bool:
        return any(a == self.agent and t0 <= t < t1 for a, t0, t1 in self.f.silent)

    def send(self, frames: list[can.Message], tick: int, t: float) -> None:
        if self.silent_at(t):
            self.stats["silenced"] += len(frames)
            frames = []
        for m in frames:
            if self.f.loss and self.rng.random() < self.f.loss:
                self.stats["dropped"] += 1
                continue
            if self.f.corrupt and self.rng.random() < self.f.corrupt:
                data = bytearray(m.data)
                bit = int(self.rng.integers(0, 8 * len(data)))
                data[bit // 8] ^= 1 << (bit % 8)
                m = can.Message(arbitration_id=m.arbitration_id, is_extended_id=False, dlc=m.dlc, data=bytes(data))
                self.stats["corrupted"] += 1
            copies = 2 if (self.f.duplicate and self.rng.random() < self.f.duplicate) else 1
            self.stats["duplicated"] += copies - 1
            for _ in range(copies):
                self.queue.append((tick + self.f.delay_ticks, m))
        due = [m for when, m in self.queue if when <= tick]
        self.queue = [(when, m) for when, m in self.queue if when > tick]
        for m in due:
            self.bus.send(m)
            self.stats["sent"] += 1
