"""What an agent knows of its neighbours, or of the reference: the C core's link table
(fc_can_link, whose header states the rules) through cffi, so that every transport and
the C loop of `--bus codec` apply the same rules.

A state is valid when every part of one tick has arrived with a good check from a
configured neighbour, with no value "not available". A frame whose tick is not newer
than the last accepted one (a replay or a duplicate) is counted as stale and never
taken as fresh. A neighbour silent for more than `timeout_ticks` is lost: its weight
drops to 0 until a fresh state arrives again.
"""
from __future__ import annotations

import numpy as np

from .._core import lib
from .codec import Codec, Decoded, check

OUTCOMES = {lib.FC_CAN_LINK_ACCEPTED: "accepted", lib.FC_CAN_LINK_STALE: "stale",
            lib.FC_CAN_LINK_OUT_OF_RANGE: "out_of_range", lib.FC_CAN_LINK_OWN: "own",
            lib.FC_CAN_LINK_FOREIGN: "foreign", lib.FC_CAN_LINK_NOT_NEIGHBOUR: "not_neighbour",
            lib.FC_CAN_LINK_IGNORED: "ignored"}
LINK_STATS = ("accepted", "stale", "replayed", "out_of_range", "lost_events", "recoveries")
ROUTING_STATS = ("own", "foreign", "not_neighbour")


def link_stats(c) -> dict:
    """The link statistics of an fc_can_link (cdata)."""
    return {k: int(getattr(c.stats, k)) for k in LINK_STATS}


def routing_stats(c) -> dict:
    return {k: int(getattr(c.stats, k)) for k in ROUTING_STATS}


def link_config(neighbours, weights, timeout_ticks: int, own: int, n_agents: int, ffi=None):
    """An fc_can_link_config of neighbours' states (in `ffi`'s module: pyfc._core by default)."""
    ffi = Codec.default_ffi() if ffi is None else ffi
    cfg = ffi.new("fc_can_link_config *")
    cfg.kind, cfg.own, cfg.n_agents = lib.FC_CAN_KIND_STATE, int(own), int(n_agents)
    nb = [int(a) for a in neighbours]
    if len(nb) > lib.FC_CAN_LINK_MAX_SLOTS:
        raise ValueError(f"a link table holds at most {lib.FC_CAN_LINK_MAX_SLOTS} neighbours, got {len(nb)}")
    w = np.asarray(weights, dtype=np.float64).ravel()
    if w.size != len(nb):
        raise ValueError(f"weights: one per neighbour ({len(nb)}), got {w.size}")
    cfg.n_slots = len(nb)
    for b, (a, wb) in enumerate(zip(nb, w)):
        cfg.agent[b], cfg.weight[b] = a, wb
    cfg.timeout = int(timeout_ticks)
    return cfg


def reference_config(ffi=None):
    ffi = Codec.default_ffi() if ffi is None else ffi
    cfg = ffi.new("fc_can_link_config *")
    cfg.kind, cfg.n_slots, cfg.timeout = lib.FC_CAN_KIND_REFERENCE, 1, 0  # the reference is never lost
    return cfg


class LinkTable:
    """fc_can_link for the states of `neighbours` (agent IDs, slot order) as seen by agent `own`
    of a network with IDs 1..n_agents; or, with reference=True, for the master's reference."""

    def __init__(self, codec: Codec, neighbours=(), weights=(), timeout_ticks: int = 10, own: int = 1,
                 n_agents: int = 1, reference: bool = False):
        self.codec, self.be = codec, codec.be
        ffi = self.be.ffi
        self.neighbours = [] if reference else [int(a) for a in neighbours]
        self.slot = {a: b for b, a in enumerate(self.neighbours)}
        cfg = reference_config(ffi) if reference else link_config(neighbours, weights, timeout_ticks, own, n_agents,
                                                                  ffi)
        self._c = ffi.new("fc_can_link *")
        check(self.be.lib.fc_can_link_init(self._c, cfg, codec._c), "link table")
        self.order = codec.order + 1 if reference else codec.order
        B = 1 if reference else len(self.neighbours)
        # the values in the codec's fc_real (float32 for a float32 agent)
        self._x, self._a, self._age = self.be.array((B, self.order)), self.be.array(B), np.zeros(B, dtype=np.int64)
        self._x[:], self._a[:] = 0, 0
        self._x_c, self._a_c = self.be.buffer(self._x), self.be.buffer(self._a)
        self._age_c = ffi.new("long[]", max(B, 1))

    @classmethod
    def for_reference(cls, codec: Codec) -> "LinkTable":
        return cls(codec, reference=True)

    def accept(self, d: Decoded, now: int) -> str:
        """Takes one decoded frame received during tick `now`; returns what became of it."""
        return OUTCOMES[self.be.lib.fc_can_link_accept(self._c, d.c, int(now))]

    def snapshot(self, now: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(x_nb (B, n), a_nb (B,), age (B,)) for the step of tick `now`."""
        check(self.be.lib.fc_can_link_snapshot(self._c, int(now), self._x_c, self._a_c, self._age_c), "link snapshot")
        self._age[:] = [self._age_c[b] for b in range(self._age.size)]
        return self._x.copy(), self._a.copy(), self._age.copy()

    def has_fresh(self, now: int) -> bool:
        """Every neighbour that is not lost has delivered all parts of tick `now`."""
        return bool(self.be.lib.fc_can_link_has_fresh(self._c, int(now)))

    @property
    def lost(self) -> np.ndarray:
        return np.array([bool(self._c.lost[b]) for b in range(len(self.neighbours))])

    @property
    def stats(self) -> dict:
        return link_stats(self._c)

    @property
    def routing(self) -> dict:
        return routing_stats(self._c)
