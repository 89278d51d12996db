"""The master of a run: SYNC and the reference each tick, and the record."""
from __future__ import annotations

import can
import numpy as np

from .codec import Codec


class Master:
    def __init__(self, sc, bus: can.BusABC, codec: Codec, loss: float = 0.0, seed: int = 0):
        """loss: the probability that a frame of the master's (SYNC, reference) is dropped
        (the SIL's --master-loss), drawn from the fault stream of agent id 0 (pyfc.can.faults)."""
        self.sc, self.bus, self.codec = sc, bus, codec
        self.sent = 0
        self.tx = None
        if loss > 0:
            from .faults import Faults, Transmitter
            self.tx = Transmitter(0, Faults(loss=loss, seed=seed).validate(), bus)

    @property
    def out_of_range(self) -> int:
        """Reference frames sent with a value "not available" (beyond its encoding's range)."""
        return self.codec.out_of_range

    def tick(self, k: int, dt: float) -> None:
        frames = [self.codec.sync(k)] + self.codec.reference(self.sc.reference.derivatives(k * dt, self.sc.order), k)
        if self.tx is not None:
            self.tx.send(frames, k, k * dt)
        else:
            for m in frames:
                self.bus.send(m)
        self.sent += len(frames)

    @property
    def dropped(self) -> int:
        """Frames of the master's its faults dropped."""
        return 0 if self.tx is None else self.tx.stats["dropped"]

    def close(self, steps: int) -> None:
        """SYNC(steps), never faulted: an agent whose last SYNC was lost learns that the run
        has moved past it and finishes (not counted in `sent`)."""
        self.bus.send(self.codec.sync(steps))


def assemble(sc, nodes_x: list[np.ndarray], nodes_u: list[np.ndarray], nodes_qu: list[np.ndarray], steps: int,
             dt: float, quantizer: str, failure: str | None):
    """A sim.Result from the per-agent records of the SIL's agent processes, through the
    same Recorder as every other run (theta/lam are not sent over the bus: zeros, no drift)."""
    from ..sim import Recorder, reference_at_ticks

    done = steps
    for X in nodes_x:
        finite = np.flatnonzero(~np.all(np.isfinite(X), axis=1))
        if finite.size:
            done = min(done, int(finite[0]) - 1)
    X = np.stack(nodes_x, axis=1)
    rec = Recorder(scenario=sc.name, quantizer=quantizer, dt=dt, steps=steps, x0=X[0],
                   yr_of=reference_at_ticks(sc.reference, dt))
    rec.add(X[1: done + 1], np.stack(nodes_u, axis=1)[:done], np.stack(nodes_qu, axis=1)[:done])
    return rec.finish(failure)
