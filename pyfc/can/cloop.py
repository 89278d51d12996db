"""`pyfc run --bus codec`: the frame path of `--bus virtual` inside the C closed loop.

pyfc/_bus.c runs every tick in C: the master's SYNC and reference frames, each
agent's state frames through its faults (the same PCG32 draws, seeded (seed,
agent)) and transmit queue, each receiver's decode and link tables (fc_can_link),
fc_agent_step with its own view of the neighbours, and its plant (RK4), in chunks
of ticks per call as pyfc.sim's C loop. The rules are the Python path's, call for
call (pyfc/can/node.py, faults.py, master.py), so the run, its failure and its
frame statistics are those of run_virtual, bit for bit (tests/test_can_codec_loop.py).
A plant that is not in C (a strict-feedback plant of Python callables) is advanced
from Python after each tick, as Node does.
"""
from __future__ import annotations

import numpy as np

from .._core import lib
from .._status import message, name
from ..network import Controllers
from ..plants import is_c_plant
from .codec import Codec
from .faults import Faults
from .link import link_config, reference_config
from .node import LinkConfig, node_stats

TX_STATS = ("sent", "dropped", "duplicated", "corrupted", "silenced", "out_of_range")
_CONTEXT = {lib.PYFC_BUS_STAGE_STEP: "Agent.step", lib.PYFC_BUS_STAGE_PLANT: "plant"}


def _check(st: int, what: str) -> None:
    if st != lib.FC_OK:
        raise ValueError(f"{what}: {message(st)} [{name(st)}]")


class CodecLoop:
    """The network of `sc` on the encoded bus, as pyfc_bus_run's structures: a node per agent
    with its link tables, random stream, faults and plant state; the controllers. real: the
    agents' arithmetic (pyfc._backend), which the codec and link tables use too."""

    def __init__(self, sc, dt: float, link: LinkConfig, faults: Faults, real: str = "float64", auth=None):
        faults.validate()
        link.check()
        sc = link.deploy(sc, real)  # as Node: the controller's state resolution is this encoding's rounding
        N, n = sc.n_agents, sc.order
        self.sc, self.dt, self.N, self.n = sc, float(dt), N, n
        self.codec = Codec(n, link.encoding(sc), real, auth)
        self.be = be = self.codec.be
        ffi, blib = be.ffi, be.lib
        self.ctrl = Controllers(sc.configs, sc.graph, real=real)
        self.net = net = ffi.new("pyfc_bus_net *")
        net.n_agents, net.order = N, n
        net.codec = self.codec._c[0]
        if auth is not None:  # the codec's instance, copied (a plain struct: the built-in CMAC)
            net.auth, net.secoc = 1, self.codec._s[0]
        net.rates = ffi.new("pyfc_fault_rates *", (float(faults.loss), float(faults.corrupt),
                                                   float(faults.duplicate)))[0]
        net.delay, net.substeps, net.dt = faults.delay_ticks, sc.substeps, self.dt
        self.nodes = ffi.new("pyfc_bus_node[]", N)  # zeroed: the loop's own fields start at 0
        timeout = link.timeout_ticks(self.dt)
        for i in range(N):
            nd, agent = self.nodes[i], i + 1
            nd.id, nd.mu = agent, float(sc.graph.pinning[i])
            silent = [(t0, t1) for a, t0, t1 in faults.silent if a == agent]
            nd.n_silent = len(silent)
            for w, (t0, t1) in enumerate(silent):
                nd.silent_from[w], nd.silent_to[w] = t0, t1
            restarts = sorted(t for a, t in faults.restart if a == agent)
            nd.n_restarts = len(restarts)
            for w, t in enumerate(restarts):
                nd.restart_at[w] = t
            nd.event_threshold, nd.event_max_ticks = link.event_threshold, link.event_max_ticks(self.dt)
            for l in range(n):
                nd.x[l] = sc.x0[i][l]
            blib.pyfc_rng_seed(ffi.addressof(nd, "rng"), faults.seed, agent)
            nb = sc.graph.neighbours(i)
            cfg = link_config([int(j) + 1 for j in nb], sc.graph.adjacency[i, nb], timeout, agent, N, ffi)
            _check(blib.fc_can_link_init(ffi.addressof(nd, "links"), cfg, self.codec._c),
                   f"link table of agent {agent}")
            _check(blib.fc_can_link_init(ffi.addressof(nd, "reference"), reference_config(ffi), self.codec._c),
                   f"reference table of agent {agent}")
        self.c_plant = sc.plant.c_plant(be) if is_c_plant(sc.plant) else ffi.NULL
        # SYNC + the reference, and per agent at most 2 parts x 2 copies released a tick (one fixed delay)
        self.bus = ffi.new("pyfc_bus_slot[]", 1 + lib.FC_CAN_MAX_PARTS + 2 * lib.FC_CAN_MAX_PARTS * N)
        self.work = be.array(max(1, self.ctrl.workspace_size))
        self.plant_work = np.empty(4 * n + 1)  # fc_plant_real: one agent's RK4 and its held q(u)
        self.u, self.qu = be.array(N), be.array(N)
        self._c = [be.buffer(self.work), ffi.from_buffer("fc_plant_real[]", self.plant_work), be.buffer(self.u),
                   be.buffer(self.qu)]
        self._done, self._failed, self._stage = ffi.new("long *"), ffi.new("int *"), ffi.new("int *")
        self.rec = ffi.new("pyfc_sim_record *")

    def run(self, yr: np.ndarray, stride: int, first: int, count: int, buf=None, x=True):
        """Ticks first..first+count-1 into the rows of `buf` (a pyfc.record.Chunk of float64 rows, or
        None: nothing recorded; x=False: the states are the caller's). yr: reference rows (rounded
        here to the agents' arithmetic). Returns (status, ticks done, failing node, stage)."""
        be, rec = self.be, self.rec
        ffi = be.ffi
        rec.x = rec.u = rec.qu = rec.theta = ffi.NULL
        setattr(rec, "lambda", ffi.NULL)  # a Python keyword
        rec.rules = 0
        if buf is not None:
            if x:
                rec.x = ffi.from_buffer("double[]", buf.x)
            rec.u, rec.qu = ffi.from_buffer("double[]", buf.u), ffi.from_buffer("double[]", buf.qu)
            if buf.lam is not None:
                setattr(rec, "lambda", ffi.from_buffer("double[]", buf.lam))
            if buf.theta is not None:
                rec.theta, rec.rules = ffi.from_buffer("double[]", buf.theta), buf.theta.shape[3]
        work, plant_work, u, qu = self._c
        st = be.lib.pyfc_bus_run(self.net, self.nodes, self.ctrl._agents, self.c_plant,
                                 be.buffer(np.ascontiguousarray(yr, dtype=be.dtype)), stride, first, count, self.bus,
                                 len(self.bus), work, self.work.size, plant_work, self.plant_work.size, u, qu, rec,
                                 self._done, self._failed, self._stage)
        return st, self._done[0], self._failed[0], self._stage[0]

    def state(self, i: int) -> np.ndarray:
        return np.array([self.nodes[i].x[l] for l in range(self.n)])

    def set_state(self, i: int, x: np.ndarray) -> None:
        for l in range(self.n):
            self.nodes[i].x[l] = x[l]

    def stats(self) -> dict:
        """The frame statistics, in run_virtual's schema."""
        agents = []
        for i in range(self.N):
            nd = self.nodes[i]
            tx = {k: int(getattr(nd.tx, k)) for k in TX_STATS}
            rx = {"frames": int(nd.rx.frames), "sync": int(nd.rx.sync), "FC_E_CAN_CRC": int(nd.rx.crc),
                  "FC_E_CAN_DLC": int(nd.rx.dlc), "FC_E_CAN_ID": int(nd.rx.id), "FC_E_AUTH": int(nd.rx.auth)}
            agents.append(node_stats(i + 1, tx, rx, nd.links, nd.reference))
        return {"master_sent": int(self.net.master_sent), "master_out_of_range": int(self.net.master_out_of_range),
                "agents": agents}


def run_codec(sc, steps: int, dt: float, link: LinkConfig, faults: Faults, progress=None, record_every: int = 1,
              real: str = "float64", auth=None):
    """run_virtual's run (Result, stats), with the frame path in C: the same Recorder, fed a
    chunk of ticks per C call (record_every K keeps every K-th sample, the metrics use every tick).
    real: the agents' arithmetic, on pyfc._core or pyfc._core_f32 (the plant in double either way)."""
    from ..sim import CHUNKS, Recorder, _reference_rows, check_record_every, chunk_ticks, reference_at_ticks, rules_of

    record_every = check_record_every(record_every)
    loop = CodecLoop(sc, dt, link, faults, real, auth)
    N, n = sc.n_agents, sc.order
    rec = Recorder(scenario=sc.name, quantizer=sc.configs[0].quantizer.kind, dt=dt, steps=steps,
                   x0=np.stack([loop.state(i) for i in range(N)]), yr_of=reference_at_ticks(sc.reference, dt),
                   lam0=loop.ctrl.lam().astype(np.float64), theta0=loop.ctrl.theta().astype(np.float64),
                   rules=rules_of(sc.configs, n),
                   record_every=record_every)
    failure, done = None, 0
    c_plant = loop.c_plant != loop.be.ffi.NULL
    chunk = chunk_ticks(steps)
    every = max(1, steps // CHUNKS)
    while done < steps and failure is None:
        count = min(chunk, steps - done)
        buf = rec.next_chunk(count)
        if c_plant:  # the whole chunk in one call
            yr, stride = _reference_rows(sc, done, count, dt)
            st, ticks, who, stage = loop.run(yr, stride, done, count, buf)
        else:  # one tick per call; the plant in Python, as Node advances it
            st, ticks, who, stage = lib.FC_OK, 0, -1, 0
            for j in range(count):
                k = done + j
                yr, stride = _reference_rows(sc, k, 1, dt)
                row = type(buf)(*(None if a is None else a[j:j + 1] for a in
                                  (buf.x, buf.u, buf.qu, buf.theta, buf.lam)))
                st, one, who, stage = loop.run(yr, stride, k, 1, row, x=False)
                if st != lib.FC_OK:
                    break
                for i in range(N):
                    x = sc.plant.advance(k * dt, dt, sc.substeps, loop.state(i)[None, :], np.array([loop.qu[i]]))[0]
                    loop.set_state(i, x)
                    buf.x[j, i] = x
                if not np.all(np.isfinite(buf.x[j])):
                    failure = f"t = {k * dt:.4g} s: a plant state is no longer finite"
                    break
                ticks += 1
                if progress is not None and k % every == 0:
                    progress(k)
        rec.commit(ticks)
        done += ticks
        if st != lib.FC_OK:
            if stage == lib.PYFC_BUS_STAGE_REFERENCE:
                raise ValueError(f"reference frame: {message(st)} [{name(st)}]")
            if stage == lib.PYFC_BUS_STAGE_BUS:
                raise RuntimeError(f"the codec loop's bus or a transmit queue is full [{name(st)}]")
            what = _CONTEXT.get(stage, f"state frame of agent {who + 1}")
            failure = f"t = {done * dt:.4g} s: {what}: {message(st)} [{name(st)}]"
        elif progress is not None and c_plant:
            progress(done)
    return rec.finish(failure), loop.stats()
