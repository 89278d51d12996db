"""Lockstep software-in-the-loop: one OS process per agent, a master that sends
SYNC and the reference each tick and records the run.

Per tick k the master sends SYNC(k) and the reference, then waits (up to
`wait` seconds) until every agent's state frames of tick k are on the bus.
Each agent, on SYNC(k), sends its state, waits (up to `wait`) for its
neighbours' states of tick k and, if pinned, the reference, then steps its
controller and plant. With no frame lost the result is bit-for-bit the
in-process `pyfc run --bus virtual`.

A SYNC can be lost (a busy bus, or `--master-loss`). An agent still waiting for
SYNC(k) when a later SYNC arrives steps tick k with what it has received, without
sending (its neighbours' link tables age its last state, and drop it after the
timeout), counts the tick in rx.lost_sync_ticks and joins again at the SYNC it
saw. The master ends with an unfaulted SYNC(steps), repeated every 0.5 s until
every agent is done, so that an agent whose last SYNC was lost (or whose flooded
socket dropped the closing one) finishes too.

With `realtime` (`pyfc sil --realtime`) the master releases tick k at t0 + k dt on
the wall clock and gives the agents' states until the next release; an agent waits
at most half a period for its neighbours, then steps on what it has. Deadline misses
and jitter are counted per agent (pyfc/can/pacing.py). Either way the master reads
the bus unfiltered: it counts the frames it rejects by cause (the agents' acceptance
filters keep foreign IDs out of their processes) and measures the load from the
frames it saw and sent over the run's wall time (stats "measured").

    python -m pyfc.can.sil agent CONFIG.json     (started by the master)
"""
from __future__ import annotations

import dataclasses
import json
import os
import random
import subprocess
import sys
import tempfile
import time

import numpy as np

from .. import _backend
from .. import scenario as scenario_mod
from .auth import Auth, key_from_env
from .codec import Codec, FrameError, counter_tick
from .faults import Faults
from .master import Master, assemble
from .busload import InterfaceCounters, Tally
from .node import LinkConfig, Node
from .pacing import AgentClock, Schedule
from .transport import open_bus, parse

MASTER_SILENCE_S = 120.0  # an agent gives up when the bus has been silent this long
CLOSE_REPEAT_S = 0.5  # the master repeats its closing SYNC this often until every agent is done
BACKLOG_FRAMES_PER_TICK = 64  # a master behind its schedule reads at most this many queued frames a tick
LEFT_OVER_FRAMES = 10_000  # and, once every agent is done, at most this many still queued


def _scenario(cfg: dict):
    sc = scenario_mod.load(cfg["scenario"]).deployed(cfg.get("real", "float64"))
    return sc.with_quantizer(cfg["quantizer"]) if cfg.get("quantizer") else sc


# ------------------------------------------------------------------ agent side
def agent_main(path: str) -> int:
    cfg = json.loads(open(path).read())
    sc = _scenario(cfg)
    steps, dt, wait = cfg["steps"], cfg["dt"], cfg["wait"]
    link = LinkConfig(**cfg["link"])
    real = cfg.get("real", "float64")
    auth = None
    if cfg.get("auth"):  # the key from this process's environment, set by the master; never in cfg
        key = key_from_env()
        if key is None:
            raise ValueError("authenticated SIL: the agent process got no key in its environment")
        auth = Auth(key, cfg["auth"]["mac_bytes"])
    bus = open_bus(cfg["bus"], fd=Codec(sc.order, link.encoding(sc), auth=auth).fd, protocol_only=True)
    node = Node(sc, cfg["index"], bus, link, Faults(**cfg["faults"]).validate(), steps, dt, real=real, auth=auth)
    print("ready", flush=True)
    clock = AgentClock(dt) if cfg.get("realtime") else None
    synced: set[int] = set()
    failure = None
    lost_syncs = 0
    last_heard = time.monotonic()
    try:
        for k in range(steps):
            deadline = None
            overtaken = False
            while True:
                if k in synced and deadline is None:
                    node.transmit(k)
                    deadline = clock.wait_budget(k, wait) if clock else time.monotonic() + wait
                if deadline is None and synced and max(synced) > k:
                    # SYNC(k) was lost and the master has moved on: tick k runs on what
                    # arrived, unsent (the neighbours' links age this agent's state), and
                    # the agent joins again at the next SYNC it saw
                    lost_syncs += 1
                    break
                if deadline is not None:
                    if node.has_all(k) or time.monotonic() > deadline:
                        break
                    if clock and max(synced) > k:  # paced: the next period has begun, step now
                        overtaken = True
                        break
                    timeout = min(0.05, max(0.0, deadline - time.monotonic()))
                else:
                    timeout = 5.0
                m = bus.recv(timeout=timeout)
                if m is None:
                    if deadline is None and time.monotonic() - last_heard > MASTER_SILENCE_S:
                        raise TimeoutError(f"nothing from the master for {MASTER_SILENCE_S:g} s")
                    continue
                d = node.absorb(m, k)
                if d is not None and d.kind in ("sync", "reference"):  # the master, not anyone's traffic
                    last_heard = time.monotonic()
                if d is not None and d.kind == "sync":  # the master may be ahead of this agent
                    tick = counter_tick(d.counter, k + 128) if d.tick is None else d.tick
                    synced.add(tick)
                    if clock:
                        clock.synced(tick)
            complete = clock is not None and node.has_all(k)
            node.step(k)
            if clock:
                clock.stepped(k, complete, overtaken)
            synced = {j for j in synced if j > k}
    except Exception as exc:  # reported to the master in the record
        failure = f"agent {node.id} at tick {k}: {exc}"
    finally:
        bus.shutdown()
    node.rx["lost_sync_ticks"] = lost_syncs
    stats = node.stats()
    if clock:
        stats["realtime"] = clock.report()
    np.savez(cfg["out"], X=node.X, U=node.U, QU=node.QU, stats=json.dumps(stats), failure=json.dumps(failure))
    return 0


# ------------------------------------------------------------------ master side
def _record(path: str, i: int, steps: int, n: int, killed: bool):
    """An agent process's record, or, for one that left none, NaNs and why."""
    if os.path.exists(path):
        return dict(np.load(path))
    why = "did not finish and was ended" if killed else "left no record"
    stats = {"agent": i + 1, "tx": {"sent": 0}, "rx": {}, "links": {}}
    return {"X": np.full((steps + 1, n), np.nan), "U": np.full(steps, np.nan), "QU": np.full(steps, np.nan),
            "stats": json.dumps(stats), "failure": json.dumps(f"agent {i + 1} {why}")}



class _Tallied:
    """The master's bus with every frame it sends tallied (the frames its faults drop never are)."""

    def __init__(self, bus, tally: Tally):
        self.bus, self.tally = bus, tally
        self.counting = True

    def send(self, msg, timeout=None) -> None:
        self.bus.send(msg, timeout)
        if self.counting:
            self.tally.add(msg)


def run_sil(scenario: str, bus_spec: str | None, quantizer: str | None, duration: float | None, dt: float | None,
            link: LinkConfig, faults: Faults, wait: float = 2.0, progress=None, real: str = "float64",
            master_loss: float = 0.0, realtime: bool = False, auth=None, pil: dict | None = None):
    """real: the agents' arithmetic (pyfc._backend), each agent process on pyfc._core or pyfc._core_f32.
    master_loss: the probability that each SYNC or reference frame is dropped (seeded by faults.seed).
    realtime: release tick k at t0 + k dt on the wall clock (pyfc/can/pacing.py) instead of as soon
    as the last tick's states are in; each agent waits at most half a period for its neighbours.
    auth: a pyfc.can.auth.Auth; its key reaches the agent processes through their environment only.
    pil: processor-in-the-loop (pyfc/can/pil.py: prepare()): agent pil["index"] runs on the firmware
    in QEMU, bridged by a pyfc.can.pil process; its figures come back in stats["firmware"]."""
    if not 0.0 <= master_loss <= 1.0:
        raise ValueError(f"master_loss must be a probability in [0, 1], got {master_loss}")
    if os.path.exists(scenario):  # a file: the agents run elsewhere
        scenario = os.path.abspath(scenario)
    sc = _scenario({"scenario": scenario, "quantizer": quantizer, "real": _backend.check_real(real)})
    dt = sc.dt if dt is None else dt
    steps = int(round((sc.duration if duration is None else duration) / dt))
    if steps < 1:
        raise ValueError(f"duration must be at least one control period dt ({dt} s)")
    if link.event_threshold:
        raise ValueError("event-triggered sending runs in process: pyfc run --bus virtual --event-threshold X")
    kind, kw = parse(bus_spec)
    if kind == "virtual":
        raise ValueError("the virtual bus lives in one process: use pyfc run --bus virtual")
    if kind == "udp_multicast" and "@" not in bus_spec:  # a port of our own, so runs do not mix
        # (bus_spec is a string here: without --bus, parse() gives "config")
        bus_spec = f"udp_multicast:{kw['channel']}@{random.randint(20000, 60000)}"
    codec = Codec(sc.order, link.encoding(sc), real, auth)  # the master encodes in the agents' arithmetic
    # the master's acceptance filter is the agents' (SocketCAN): a foreign flood costs it nothing;
    # the interface's own counters tell how many frames the filters kept out
    bus = open_bus(bus_spec, fd=codec.fd, protocol_only=True)
    counters = InterfaceCounters(kw["channel"]) if kind == "socketcan" else None
    work = tempfile.mkdtemp(prefix="pyfc-sil-")
    procs = []
    try:
        for i in range(sc.n_agents):
            cfg = {"scenario": scenario, "quantizer": quantizer, "real": real, "index": i, "bus": bus_spec,
                   "steps": steps, "dt": dt, "wait": wait, "realtime": bool(realtime), "link": dataclasses.asdict(link),
                   "faults": dataclasses.asdict(faults), "out": os.path.join(work, f"agent{i + 1}.npz"),
                   "auth": None if auth is None else {"mac_bytes": auth.mac_bytes}}
            path = os.path.join(work, f"agent{i + 1}.json")
            with open(path, "w") as f:
                json.dump(cfg, f)
            # run from the work folder: `python -m` puts the cwd first on sys.path, and a
            # source checkout there would shadow the installed (compiled) package
            env = None if auth is None else {**os.environ, **auth.env()}
            module = "pyfc.can.sil"
            if pil is not None and i == pil["index"]:
                cfg["firmware"] = pil
                with open(path, "w") as f:
                    json.dump(cfg, f)
                module = "pyfc.can.pil"
            procs.append(subprocess.Popen([sys.executable, "-m", module, "agent", path],
                                          stdout=subprocess.PIPE, text=True, cwd=work, env=env))
        for p in procs:
            line = p.stdout.readline().strip()
            if line != "ready":
                raise RuntimeError(f"an agent process failed to start (said {line!r})")
        wire = Tally()
        tallied = _Tallied(bus, wire)
        master = Master(sc, tallied, codec, master_loss, faults.seed)
        n_parts = codec.state_parts
        seen = {"frames": 0, "missing_ticks": 0}
        rejected = {"FC_E_CAN_ID": 0, "FC_E_CAN_DLC": 0, "FC_E_CAN_CRC": 0}
        every = max(1, steps // 200)

        def take(m, now: int):
            """Counts and tallies one frame heard during tick `now`; what it carried, or None if it
            failed its checks."""
            seen["frames"] += 1
            try:
                d = codec.decode(m, now)
            except FrameError as exc:
                rejected[exc.reason] = rejected.get(exc.reason, 0) + 1
                wire.add(m)
                return None
            if d.kind == "state":
                wire.add(m)  # (SYNC and reference: the master's own, tallied when sent)
            return d

        schedule = Schedule(dt) if realtime else None
        start = time.monotonic()
        for k in range(steps):
            dead = [i + 1 for i, p in enumerate(procs) if p.poll() is not None]
            if dead:  # its record says why
                break
            if schedule:
                schedule.release(k)
            master.tick(k, dt)
            got: set[tuple[int, int]] = set()
            deadline = schedule.end_of(k) if schedule else time.monotonic() + wait
            backlog = 0  # frames read after the deadline: a late master reads what is queued, boundedly
            while len(got) < sc.n_agents * n_parts:
                left = deadline - time.monotonic()
                if left <= 0:
                    if backlog >= BACKLOG_FRAMES_PER_TICK:  # (a flood on a protocol ID never runs dry)
                        break
                    backlog += 1
                m = bus.recv(timeout=min(0.05, max(0.0, left)))
                if m is None:
                    if left <= 0:
                        break
                    continue
                d = take(m, k)
                if d is not None and d.kind == "state" and counter_tick(d.counter, k + 1) == k:
                    got.add((d.agent, d.part))
            if len(got) < sc.n_agents * n_parts:
                seen["missing_ticks"] += 1
                if schedule:
                    schedule.overruns += 1
            if progress is not None and k % every == 0:
                progress(k)
        end = time.monotonic()
        tallied.counting = False  # the closing SYNC is not part of the run's traffic
        master.close(steps)
        closes, closed_at = 1, time.monotonic()
        # the agents' last states may still come (a slow machine): heard until every agent is done
        until = time.monotonic() + 60 + 2 * wait
        left_over = 0
        while time.monotonic() < until and left_over < LEFT_OVER_FRAMES:
            alive = any(p.poll() is None for p in procs)
            if alive and time.monotonic() - closed_at > CLOSE_REPEAT_S:  # a flooded socket may drop it
                master.close(steps)
                closes, closed_at = closes + 1, time.monotonic()
            m = bus.recv(timeout=0.05 if alive else 0.0)
            if m is None:
                if not alive:
                    break
                continue
            left_over += not alive  # once the agents are done, only what is queued (a flood never ends)
            d = take(m, steps - 1)
            if d is not None and d.kind == "state":
                end = time.monotonic()
        measured = {"paced": bool(realtime), **wire.load(end - start, link.bitrate, link.data_bitrate)}
        if counters is not None:
            measured["interface"] = counters.delta()
        unfinished = []
        for i, p in enumerate(procs):
            try:
                p.wait(timeout=60 + 2 * wait)
            except subprocess.TimeoutExpired:  # (its neighbour died: it waits out every tick) ended here
                p.kill()
                p.wait()
                unfinished.append(i)
        recs = [_record(os.path.join(work, f"agent{i + 1}.npz"), i, steps, sc.order, i in unfinished)
                for i in range(sc.n_agents)]
        failures = [json.loads(str(r["failure"])) for r in recs]
        failure = next((f for f in failures if f), None)
        agents = [json.loads(str(r["stats"])) for r in recs]
        if measured.get("interface"):  # what the run sent, the closing SYNC included; the rest is others'
            ours = master.sent - master.dropped + closes + sum(a["tx"]["sent"] for a in agents)
            measured["interface"]["other_frames"] = measured["interface"]["frames_on_bus"] - ours
        result = assemble(sc, [r["X"] for r in recs], [r["U"] for r in recs], [r["QU"] for r in recs], steps, dt,
                          sc.configs[0].quantizer.kind, failure)
        stats = {"master_sent": master.sent, "master_dropped": master.dropped, "master_out_of_range": master.out_of_range,
                 "master_received": seen["frames"], "master_rejected": rejected, "master_closing_syncs": closes,
                 "ticks_with_missing_states": seen["missing_ticks"],
                 "measured": measured,
                 "agents": agents}
        if pil is not None:
            stats["firmware"] = agents[pil["index"]].pop("firmware", {"agent": pil["index"] + 1, "steps": 0})
        if schedule:  # the agents' own figures beside the master's
            stats["realtime"] = {**schedule.report(),
                                 "agents": [{"agent": a["agent"], **a.pop("realtime", {})} for a in agents]}
        return result, stats
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
        bus.shutdown()


if __name__ == "__main__":
    if len(sys.argv) == 3 and sys.argv[1] == "agent":
        sys.exit(agent_main(sys.argv[2]))
    print("usage: python -m pyfc.can.sil agent CONFIG.json (started by pyfc sil)", file=sys.stderr)
    sys.exit(2)
