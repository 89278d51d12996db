"""One agent on the bus: its controller, its plant, its view of the neighbours.

The same Node runs in every transport: all of them in one process on
python-can's virtual bus (`pyfc run --bus virtual`), or one per OS process
over SocketCAN or UDP multicast (`pyfc sil`); pyfc/_bus.c repeats its rules
in C (`pyfc run --bus codec`). Per tick k it
  1. sends its state x(t_k) (unless the event trigger holds it back),
  2. absorbs the frames of tick k: neighbours' states, the reference,
  3. steps its controller with the neighbours' last valid states (a lost
     neighbour's weight is 0), holds q(u) and advances its plant to t_{k+1}.
"""
from __future__ import annotations

import dataclasses

import can
import numpy as np

from ..agent import Agent
from ..plants import ExamplePlant
from .codec import Codec, Decoded, FrameError
from .encoding import Encoding
from .faults import Faults, Transmitter
from .link import LinkTable, link_stats, routing_stats


@dataclasses.dataclass
class LinkConfig:
    # None: the scenario's [can] choice (pyfc.can.encoding); an lsb applies to every value of its group
    state_encoding: str | None = None
    state_lsb: float | None = None
    reference_encoding: str | None = None
    reference_lsb: float | None = None
    timeout: float = 0.1  # s without a valid state before a neighbour is lost
    event_threshold: float = 0.0  # send only when some |x_l - x_l,sent| exceeds this (0: every tick)
    event_max_interval: float = 0.5  # s: send at least this often
    bitrate: float = 1_000_000
    data_bitrate: float | None = None  # CAN FD data phase (None: the nominal bitrate, no switch)

    def encoding(self, sc) -> Encoding:
        """The scenario's encoding with this configuration's choices."""
        return sc.can.override(self.state_encoding, self.state_lsb, self.reference_encoding, self.reference_lsb)

    def deploy(self, sc, real: str = "float64"):
        """The scenario with state_resolution = "auto" set for this encoding (Scenario.deployed): the
        rounding of the x_1 an agent receives, half an lsb of its fixed-point code, or float32's."""
        g = self.encoding(sc).state
        if g.encoding == "float32":
            return sc.deployed("float32")
        return sc.deployed(real, g.lsbs(sc.order)[0])

    def timeout_ticks(self, dt: float) -> int:
        return max(1, int(round(self.timeout / dt)))

    def event_max_ticks(self, dt: float) -> int:
        return max(1, int(round(self.event_max_interval / dt)))

    def check(self) -> "LinkConfig":
        if self.event_threshold > 0 and self.timeout <= self.event_max_interval:
            raise ValueError(f"with event-triggered sending the link timeout ({self.timeout} s) must exceed "
                             f"event_max_interval ({self.event_max_interval} s), or neighbours flap to lost")
        return self


def node_stats(agent: int, tx: dict, rx: dict, links, reference) -> dict:
    """The statistics of one agent, from its counters and its link tables' (fc_can_link cdata):
    one schema for every transport and the C loop."""
    ref = link_stats(reference)
    rx = {"frames": rx["frames"], **routing_stats(links), "sync": rx["sync"], "reference": ref["accepted"],
          "stale_reference": ref["stale"], "reference_out_of_range": ref["out_of_range"],
          "FC_E_CAN_CRC": rx["FC_E_CAN_CRC"], "FC_E_CAN_DLC": rx["FC_E_CAN_DLC"], "FC_E_CAN_ID": rx["FC_E_CAN_ID"],
          "FC_E_AUTH": rx.get("FC_E_AUTH", 0),  # authenticated frames whose MAC did not verify
          "lost_sync_ticks": rx.get("lost_sync_ticks", 0)}  # the SIL's agents only (pyfc/can/sil.py)
    return {"agent": agent, "tx": dict(tx), "rx": rx, "links": link_stats(links)}


class Node:
    def __init__(self, sc, i: int, bus: can.BusABC, link: LinkConfig, faults: Faults, steps: int, dt: float,
                 record: bool = True, real: str = "float64", auth=None):
        """real: the controller's arithmetic (pyfc._backend), and the codec's and link tables' (an
        agent encodes and decodes in its own fc_real); the plant runs in double either way.
        auth: a pyfc.can.auth.Auth (every frame secured and verified), or None."""
        sc = link.deploy(sc, real)  # the controller's state resolution: this encoding's rounding
        self.sc, self.i, self.id, self.bus, self.dt = sc, i, i + 1, bus, dt
        self.n = sc.order
        nb = sc.graph.neighbours(i)
        self.codec = Codec(self.n, link.encoding(sc), real, auth)
        self.agent = Agent(sc.configs[i], len(nb), real=real)
        self.mu = float(sc.graph.pinning[i])
        self.links = LinkTable(self.codec, [int(j) + 1 for j in nb], sc.graph.adjacency[i, nb], link.timeout_ticks(dt),
                               own=self.id, n_agents=sc.n_agents)
        self.ref_link = LinkTable.for_reference(self.codec)
        self.tx = Transmitter(self.id, faults, bus)
        self.restarts = sorted(t for a, t in faults.restart if a == self.id)
        if isinstance(sc.plant, ExamplePlant):
            self.plant = ExamplePlant({1: "example1", 2: "example2"}[int(sc.plant._p.kind)], 1,
                                      sc.plant._p.dist_amplitude, sc.plant._p.dist_omega)
        else:
            self.plant = sc.plant
        self.x = np.array(sc.x0[i], dtype=np.float64)
        link.check()
        self.ev_threshold = link.event_threshold
        self.ev_max = link.event_max_ticks(dt)
        self.last_sent: np.ndarray | None = None
        self.last_sent_tick = -(10**9)
        self.u = self.qu = float("nan")  # the control of the last step
        # record=True: the whole run in X, U, QU (the SIL's agent processes); False: the caller
        # reads x, u, qu after each step (run_virtual streams them into a Recorder)
        self.X = self.U = self.QU = None
        if record:
            self.X = np.full((steps + 1, self.n), np.nan)
            self.U = np.full(steps, np.nan)
            self.QU = np.full(steps, np.nan)
            self.X[0] = self.x
        self.rx = {"frames": 0, "sync": 0, "FC_E_CAN_CRC": 0, "FC_E_CAN_DLC": 0, "FC_E_CAN_ID": 0, "FC_E_AUTH": 0}

    # -- 1. transmit ------------------------------------------------------
    def transmit(self, k: int) -> None:
        t = k * self.dt
        if self.ev_threshold > 0 and self.last_sent is not None:
            moved = float(np.max(np.abs(self.x - self.last_sent)))
            if moved <= self.ev_threshold and k - self.last_sent_tick < self.ev_max:
                self.tx.send([], k, t)  # still releases delayed frames
                return
        before = self.codec.out_of_range
        frames = self.codec.state(self.id, self.x, k)  # a non-finite state fails here
        self.tx.stats["out_of_range"] += self.codec.out_of_range - before  # sent as "not available"
        self.tx.send(frames, k, t)
        if not self.tx.silent_at(t):
            self.last_sent, self.last_sent_tick = self.x.copy(), k

    # -- 2. receive -------------------------------------------------------
    def absorb(self, msg: can.Message, k: int) -> Decoded | None:
        """Takes one received frame; returns what it carried (None if it failed its checks)."""
        self.rx["frames"] += 1
        try:
            d = self.codec.decode(msg, k)
        except FrameError as exc:
            self.rx[exc.reason] = self.rx.get(exc.reason, 0) + 1
            return None
        if d.kind == "sync":
            self.rx["sync"] += 1
        elif d.kind == "reference":
            self.ref_link.accept(d, k)
        else:  # own (UDP multicast loops our frames back), foreign and non-neighbour IDs are counted, not used
            self.links.accept(d, k)
        return d

    def has_all(self, k: int) -> bool:
        """All that tick k needs has arrived (for the lockstep wait)."""
        return (self.mu == 0 or self.ref_link.has_fresh(k)) and self.links.has_fresh(k)

    # -- 3. step ------------------------------------------------------------
    def step(self, k: int) -> None:
        t = k * self.dt
        if self.restarts and t >= self.restarts[0]:
            self.restarts.pop(0)
            self.agent.reset()  # estimates and quantizer back to their initial values
        x_nb, a_nb, _age = self.links.snapshot(k)
        ref = self.ref_link.snapshot(k)[0][0]  # every node, pinned or not, so that nothing piles up
        r = self.agent.step(self.x, x_nb, a_nb, self.mu, ref if self.mu > 0 else None, self.dt)
        self.u, self.qu = r["u"], r["qu"]
        self.x = self.plant.advance(t, self.dt, self.sc.substeps, self.x[None, :], np.array([r["qu"]]))[0]
        if self.X is not None:
            self.U[k], self.QU[k] = r["u"], r["qu"]
            self.X[k + 1] = self.x

    def stats(self) -> dict:
        return node_stats(self.id, self.tx.stats, self.rx, self.links._c, self.ref_link._c)
