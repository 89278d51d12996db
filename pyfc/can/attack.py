"""An attacker on the bus, for the authentication tests (docs/can.md, "Authentication").

Each tick, after the master's frames and before the agents', it sends for a target
agent (default 1), by kind:

  forge    the target's state frames with the current counter and forged values, under
           a key of its own (with authentication on) or with a valid CRC only (off);
  replay   the target's genuine frames recorded `replay_age` ticks earlier, unchanged;
  preempt  the target's state frames with the next tick's counter and forged values,
           a valid CRC and, with authentication on, the secured length with a MAC of
           random bytes (no key).

The attacker never holds the network's key: `auth_like` only tells it the MAC length.
"""
from __future__ import annotations

import hashlib
import random

import can
import numpy as np

from .auth import Auth
from .codec import STATE_ID, PART_STRIDE, Codec

KINDS = ("forge", "replay", "preempt")
ATTACKER_KEY = hashlib.sha256(b"pyfc attacker key").digest()[:16]


class Attacker:
    def __init__(self, bus: can.BusABC, sc, encoding, kinds=KINDS, real: str = "float64", auth_like=None,
                 target: int = 1, replay_age: int = 10, seed: int = 1):
        bad = [k for k in kinds if k not in KINDS]
        if bad or not kinds:
            raise ValueError(f"attack kinds must be among {', '.join(KINDS)}, got {list(kinds)}")
        if not 1 <= replay_age <= 255:
            raise ValueError(f"replay_age must be in 1..255 ticks, got {replay_age}")
        self.bus, self.kinds, self.target, self.replay_age = bus, tuple(kinds), int(target), int(replay_age)
        self.n = sc.order
        self.plain = Codec(self.n, encoding, real)
        self.mac_bytes = None if auth_like is None else auth_like.mac_bytes
        self.forger = self.plain if auth_like is None else Codec(self.n, encoding, real,
                                                                 Auth(ATTACKER_KEY, auth_like.mac_bytes))
        top = np.array(encoding.state.max_abs(self.n))
        self.forged = np.minimum(7.5, 0.9 * top) * np.where(np.arange(self.n) % 2 == 0, -1.0, 1.0)
        self.ids = {STATE_ID + PART_STRIDE * p + self.target for p in range(self.plain.state_parts)}
        self.recorded: dict[int, list[can.Message]] = {}
        self.rng = random.Random(seed)
        self.sent = {k: 0 for k in self.kinds}

    def _record(self, k: int) -> None:
        """The target's frames heard since the last tick: sent in tick k - 1."""
        while (m := self.bus.recv(timeout=0)) is not None:
            if m.arbitration_id in self.ids:
                self.recorded.setdefault(k - 1, []).append(m)
        self.recorded.pop(k - 1 - self.replay_age, None)

    def _preempt(self, k: int) -> list[can.Message]:
        frames = self.plain.state(self.target, self.forged, k + 1)
        if self.mac_bytes is None:
            return frames
        out = []
        length, _ = self.forger.wire("state")
        for m in frames:  # the secured layout, a MAC of random bytes
            data = bytes(m.data).ljust(length - self.mac_bytes, b"\0") + self.rng.randbytes(self.mac_bytes)
            out.append(can.Message(arbitration_id=m.arbitration_id, is_extended_id=False, is_fd=True,
                                   bitrate_switch=True, dlc=length, data=data))
        return out

    def tick(self, k: int) -> None:
        self._record(k)
        for kind in self.kinds:
            if kind == "forge":
                frames = self.forger.state(self.target, self.forged, k)
            elif kind == "replay":
                frames = self.recorded.get(k - self.replay_age, [])
            else:
                frames = self._preempt(k)
            for m in frames:
                self.bus.send(m)
            self.sent[kind] += len(frames)
