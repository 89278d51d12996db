"""`pyfc run --bus virtual`: every agent and the master in one process, every
state through the C codec and python-can's virtual bus."""
from __future__ import annotations

import uuid

import can
import numpy as np

from .._status import QuantizerRangeError
from .codec import Codec
from .faults import Faults
from .master import Master
from .node import LinkConfig, Node


def drain(bus: can.BusABC) -> list[can.Message]:
    out = []
    while (m := bus.recv(timeout=0)) is not None:
        out.append(m)
    return out


def run_virtual(sc, steps: int, dt: float, link: LinkConfig, faults: Faults, progress=None, record_every: int = 1,
                real: str = "float64", auth=None, attacker=None):
    """The run and its frame statistics. The agents' states, controls and estimates go
    into one Recorder (pyfc/record.py), a chunk of ticks at a time: record_every K keeps
    every K-th sample, the metrics use every tick. real: the controllers' arithmetic
    (the scenario as given: the caller deploys it, Scenario.deployed). auth: a pyfc.can.auth.Auth
    (every frame secured) or None. attacker: a callable attacker(bus) -> object with .tick(k),
    the attack's node on the bus (pyfc.can.attack), which sends after the master, before the agents."""
    from ..sim import Recorder, check_record_every, chunk_ticks, reference_at_ticks, rules_of

    record_every = check_record_every(record_every)
    channel = f"pyfc-{uuid.uuid4().hex[:8]}"
    codec = Codec(sc.order, link.encoding(sc), real, auth)  # the master encodes in the run's arithmetic too
    protocol = can.CanProtocol.CAN_FD if codec.fd else can.CanProtocol.CAN_20
    buses = [can.Bus(interface="virtual", channel=channel, protocol=protocol)
             for _ in range(sc.n_agents + 1 + (attacker is not None))]
    try:
        master = Master(sc, buses[sc.n_agents], codec)
        nodes = [Node(sc, i, buses[i], link, faults, steps, dt, record=False, real=real, auth=auth)
                 for i in range(sc.n_agents)]
        attack = None if attacker is None else attacker(buses[-1])
        views = [node.agent.estimate_views() for node in nodes]
        n, rules = sc.order, rules_of(sc.configs, sc.order)
        M = int(rules.max(initial=0))
        rec = Recorder(scenario=sc.name, quantizer=sc.configs[0].quantizer.kind, dt=dt, steps=steps,
                       x0=np.stack([node.x for node in nodes]), yr_of=reference_at_ticks(sc.reference, dt),
                       lam0=np.stack([lam[:n] for _, lam in views]),
                       theta0=np.stack([th[:n, :M] for th, _ in views]), rules=rules, record_every=record_every)
        chunk = chunk_ticks(steps)
        buf, j = None, 0  # the chunk's buffers, rows filled
        failure = None
        every = max(1, steps // 200)
        for k in range(steps):
            if buf is None or j == buf.size:
                if buf is not None:
                    rec.commit(j)
                buf, j = rec.next_chunk(min(chunk, steps - k)), 0
            master.tick(k, dt)
            if attack is not None:
                attack.tick(k)
            try:
                for node in nodes:
                    node.transmit(k)  # a non-finite state fails here (out of range is sent as such)
                for node in nodes:
                    for m in drain(node.bus):
                        node.absorb(m, k)
                    node.step(k)
            except (ValueError, QuantizerRangeError) as exc:
                failure = f"t = {k * dt:.4g} s: {exc}"
                break
            for i, node in enumerate(nodes):
                buf.x[j, i], buf.u[j, i], buf.qu[j, i] = node.x, node.u, node.qu
                theta, lam = views[i]
                buf.lam[j, i] = lam[:n]
                if buf.theta is not None:
                    buf.theta[j, i] = theta[:n, :M]
            if not np.all(np.isfinite(buf.x[j])):
                failure = f"t = {k * dt:.4g} s: a plant state is no longer finite"
                break
            j += 1
            if progress is not None and k % every == 0:
                progress(k)
        rec.commit(j)
        drain(buses[sc.n_agents])
        stats = {"master_sent": master.sent, "master_out_of_range": master.out_of_range,
                 "agents": [n.stats() for n in nodes]}
        if attack is not None:
            stats["attacker_sent"] = dict(attack.sent)
        return rec.finish(failure), stats
    finally:
        for b in buses:
            b.shutdown()
