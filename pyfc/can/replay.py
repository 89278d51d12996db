"""`pyfc replay LOG --scenario S`: a recorded bus log as input, the run's metrics from its frames alone.

The log is read with python-can's ``can.LogReader`` (candump ``-L`` .log, .asc, .blf, .trc, .csv,
.db, .mf4 with asammdf, each also gzipped as .log.gz ...). Every frame goes through the C codec
of the scenario's encoding (pyfc.can.codec.Codec), in the log's order:

* Ticks. The first SYNC's 8-bit counter is its tick: a log that starts with the run starts at
  tick 0. Frames decoded before it are placed after it, so that another node's frame with a
  valid check cannot set the clock; a log without SYNC starts at its first data frame's counter.
  A SYNC's counter is mapped to the latest tick <= now + 128 with that counter (the SIL agents'
  rule: the master may be ahead), a state's or a reference's to the latest tick <= now + 1
  (fc_can_counter_tick, the receivers' rule); `now` is the newest tick seen so far. Counters
  wrap at 256, so more than 128 ticks without any frame of the protocol are ambiguous.
* Rejected, by cause: the codec's FC_E_CAN_ID (not an ID of the protocol: other nodes' traffic,
  29-bit IDs, remote and error frames), FC_E_CAN_DLC, FC_E_CAN_CRC; then `foreign` (a good state
  frame of an agent outside the scenario's 1..N), `duplicate` (a second copy of one part of one
  tick: the first copy wins, as in the link tables), `stale` (a tick before the first SYNC's),
  `out_of_range` (a value sent as "not available": its tick has no value).
* Tracking: e_i(k) = |x_1 of agent i at tick k - y_r of the reference at tick k|, for the ticks
  where both arrived. The record spans the ticks T0..T1 of the state and reference frames, d =
  T1 - T0 + 1 of them; the tail window is ticks T0 + floor(0.9 d) .. T1 (pyfc.record's
  TAIL_FRACTION: `pyfc run`'s window of a d-tick run). The frames of tick k carry x(t_k), so
  the state after the last tick, which `pyfc run` and `pyfc sil` also count, is not on the bus.
* Loss per link: per agent, the frames expected (d x the state group's parts) against the
  distinct (tick, part) frames received within T0..T1; counter gaps: per sender and part, the
  ticks skipped between consecutive frames in the log's order.
* Jumps of q(u) need the control on the bus. No frame of the protocol carries it today, so they
  are null ("not on the bus"); a decoded frame of kind "control" (values[0] = the transmitted
  control) fills them, counted as `pyfc run` does (|s_k - s_(k-1)| > JUMP_THRESHOLD).
* Bus load, measured: every frame of the log (error frames excepted) costs the bits of
  pyfc.can.busload's worst-case model (29-bit IDs with their 20 extra arbitration bits), CAN FD
  frames with the bit-rate switch set have their data phase at the data bit rate; frames/s and
  bits/s over the log's span (its last timestamp less its first).
"""
from __future__ import annotations

import collections
import math
import os
import pathlib

import numpy as np

from ..record import JUMP_THRESHOLD, TAIL_FRACTION
from . import busload
from .._core import lib
from .codec import SYNC_ID, Codec, FrameError, counter_tick

CAUSES = ("FC_E_CAN_ID", "FC_E_CAN_DLC", "FC_E_CAN_CRC", "FC_E_AUTH", "foreign", "duplicate", "stale", "out_of_range")
AUTH_SEARCH_WRAPS = 4096  # an authenticated log may start up to 4096 x 256 ticks (2.9 h at 100 Hz) into a run


def readers() -> list[str]:
    """The suffixes can.LogReader reads (python-can's table, plugins included)."""
    from can.io import player
    getattr(player, "_update_reader_plugins", lambda: None)()  # python-can 4.x: the entry points
    return sorted(player.MESSAGE_READERS)


def read_log(path: str):
    """The log's messages, one at a time; a ValueError naming LOG and what is wrong (the file and
    its suffix are checked at once, its content while it is read)."""
    what = f"LOG {path!r}"
    if os.path.isdir(path):
        raise ValueError(f"{what}: is a directory, not a log file")
    if not os.path.exists(path):
        raise ValueError(f"{what}: no such file")
    suffixes = [s.lower() for s in pathlib.PurePath(path).suffixes]
    suffix = suffixes[-2] if suffixes[-1:] == [".gz"] and len(suffixes) >= 2 else (suffixes or [""])[-1]
    known = readers()
    if suffix not in known:
        raise ValueError(f"{what}: unknown log format {suffix or '(no suffix)'!r}: can.LogReader reads "
                         f"{', '.join(known)} (also gzipped, e.g. .log.gz)")
    return _messages(path, what, suffix)


def _messages(path: str, what: str, suffix: str):
    import can

    try:
        with can.LogReader(path) as reader:
            yield from reader
    except ImportError as exc:  # .mf4 without asammdf
        raise ValueError(f"{what}: reading {suffix} needs a package that is missing: {exc}") from None
    except Exception as exc:  # the readers raise anything from ValueError to struct.error on a bad file
        raise ValueError(f"{what}: cannot read it as a {suffix} log: {type(exc).__name__}: {exc}") from None


def message_bits(msg) -> tuple[int, int]:
    """Worst-case (nominal-rate, data-rate) bits of one logged frame (pyfc.can.busload's model).
    A 29-bit ID adds SRR, IDE and 18 ID bits to the arbitration field, with their stuff bits:
    20 + 5 in a classic frame (r1 replaces RTR's place, IDE was counted), 19 + 4 in an FD one."""
    if msg.is_fd:
        nominal, data = busload.fd_frame_bits(len(msg.data))
        return nominal + (19 + 4 if msg.is_extended_id else 0), data
    dlc = 0 if msg.is_remote_frame else min(msg.dlc, 8)
    return busload.frame_bits(dlc) + (20 + 5 if msg.is_extended_id else 0), 0


class _Stream:
    """One sender and part: counter gaps, and the (tick -> values) it delivered."""

    def __init__(self):
        self.last = None
        self.gaps = 0
        self.ticks: dict[int, tuple] = {}

    def take(self, tick: int, values) -> bool:
        """False for a second copy of a tick (the first copy wins)."""
        if tick in self.ticks:
            return False
        if self.last is not None and tick > self.last + 1:
            self.gaps += tick - self.last - 1
        self.last = tick if self.last is None else max(self.last, tick)
        self.ticks[tick] = values
        return True


def _first_sync(codec: Codec, msg):
    """An authenticated log's clock: the tick whose MAC a SYNC verifies with, searched over
    counter + 256 j for j < AUTH_SEARCH_WRAPS (no forged frame can set it); None if none does."""
    for j in range(AUTH_SEARCH_WRAPS):
        try:  # a SYNC maps to the latest tick <= now + 128 with its counter: 256 j + counter here
            return codec.decode(msg, 256 * j + 127)
        except FrameError:
            continue
    return None


def replay(messages, sc, encoding=None, bitrate: float = 1_000_000, data_bitrate: float | None = None,
           source: str = "the log", auth=None) -> dict:
    """The metrics of a logged run of scenario `sc` (a pyfc Scenario) from its frames alone, and
    the decoded series for a plot under "_series" (ticks, y_r, x_1 per agent; NaN where missing).
    auth: the run's pyfc.can.auth.Auth: every frame is verified (a MAC failure is FC_E_AUTH).
    A log without frames, or without one frame of the protocol, is a ValueError naming `source`."""
    N, n = sc.n_agents, sc.order
    codec = Codec(n, sc.can if encoding is None else encoding, auth=auth)
    rejected = collections.Counter({c: 0 for c in CAUSES})
    sync, ref = _Stream(), [_Stream() for _ in range(codec.reference_parts)]
    states = {(a, p): _Stream() for a in range(1, N + 1) for p in range(codec.state_parts)}
    controls = {a: {} for a in range(1, N + 1)}
    oor = collections.Counter()
    clock = {}  # "now": the newest tick; "start": the log's first

    def place(d) -> None:
        now = clock["now"]
        tick = d.tick if d.tick is not None else counter_tick(d.counter, now + (128 if d.kind == "sync" else 1))
        if tick < clock["start"]:
            rejected["stale"] += 1
            return
        clock["now"] = max(now, tick)
        if d.kind == "state" and not 1 <= d.agent <= N:
            rejected["foreign"] += 1
            return
        stream = (sync if d.kind == "sync" else ref[d.part] if d.kind == "reference"
                  else states[(d.agent, d.part)] if d.kind == "state" else None)
        if stream is None:  # a future actuator frame: its agent's transmitted control
            if d.kind == "control" and 1 <= d.agent <= N:
                controls[d.agent].setdefault(tick, float(d.values[0]))
            return
        if not stream.take(tick, None if d.invalid else d.values):
            rejected["duplicate"] += 1
        elif d.invalid:
            rejected["out_of_range"] += 1
            oor[d.agent if d.kind == "state" else 0] += 1

    before = []  # the frames decoded before the first SYNC: placed once it sets the clock
    frames, t_min, t_max, nominal, data, fd_frames = 0, math.inf, -math.inf, 0, 0, 0
    for msg in messages:
        frames += 1
        t_min, t_max = min(t_min, msg.timestamp), max(t_max, msg.timestamp)
        if not msg.is_error_frame:
            a, b = message_bits(msg)
            if msg.is_fd and msg.bitrate_switch:  # the data phase at the data bit rate
                nominal, data = nominal + a, data + b
            else:
                nominal += a + b
            fd_frames += bool(msg.is_fd)
        try:
            if auth is None:
                d = codec.decode(msg)
            elif clock:  # the freshness from the newest tick, as a receiver's link table has it
                d = codec.decode(msg, clock["now"])
            elif msg.arbitration_id == SYNC_ID and not msg.is_extended_id and (d := _first_sync(codec, msg)):
                clock.update(now=d.tick, start=d.tick)
                place(d)
                for m in before:  # the frames before it, decoded now that the clock is known
                    try:
                        place(codec.decode(m, d.tick))
                    except FrameError as exc:
                        rejected[exc.reason] += 1
                before = []
                continue
            else:
                if msg.arbitration_id == SYNC_ID:
                    raise FrameError(lib.FC_E_AUTH)
                before.append(msg)  # decoded once a SYNC sets the clock
                continue
        except FrameError as exc:
            rejected[exc.reason] += 1
            continue
        if clock:
            place(d)
        elif d.kind != "sync":
            before.append(d)
        else:  # the master's first SYNC: its counter is the log's first tick
            clock.update(now=d.counter, start=d.counter)
            for f in [d, *before]:
                place(f)
            before = []
    if before and auth is not None:  # no SYNC verified: nothing can be placed
        rejected["FC_E_AUTH"] += len(before)
        before = []
    if before:  # no SYNC in the log: the first data frame's counter is the first tick
        clock.update(now=before[0].counter, start=before[0].counter)
        for f in before:
            place(f)
    now, start = clock.get("now"), clock.get("start")
    data_ticks = [t for s in (*ref, *states.values()) for t in s.ticks]
    if not frames:
        raise ValueError(f"{source}: no frames in the log")
    if now is None:
        raise ValueError(f"{source}: none of its {frames} frames is a frame of the protocol ({_causes(rejected)}): "
                         f"another bus, or --scenario not the recorded one ({codec.encoding.describe()})")
    t0, t1 = (min(data_ticks), max(data_ticks)) if data_ticks else (start, now)
    d = t1 - t0 + 1
    ticks = np.arange(t0, t1 + 1)
    yr = _series(ref[0], ticks, 0)
    w = t0 + int(math.floor(TAIL_FRACTION * d))
    tail = ticks >= w
    agents, x1 = [], []
    for a in range(1, N + 1):
        parts = [states[(a, p)] for p in range(codec.state_parts)]
        x = _series(parts[0], ticks, 0)
        x1.append(x)
        err = np.abs(x - yr)
        got = sum(sum(t0 <= t <= t1 for t in s.ticks) for s in parts)
        expected = d * codec.state_parts
        have = np.flatnonzero(np.isfinite(err))
        agents.append({
            "id": a,
            "tail_max_abs_error": _nanmax(err[tail]),
            "final_abs_error": float(err[have[-1]]) if have.size else None,
            "jumps": _jumps(controls[a]),
            "ticks_with_error": int(have.size),
            "frames": got, "expected": expected, "lost": expected - got,
            "loss": (expected - got) / expected,
            "counter_gaps": sum(s.gaps for s in parts),
            "out_of_range": oor[a],
        })
    ref_got = sum(sum(t0 <= t <= t1 for t in s.ticks) for s in ref)
    span = float(t_max - t_min)
    rate = data_bitrate if data_bitrate is not None else bitrate
    bus = {"frames_per_s": frames / span if span > 0 else None,
           "bits_per_s": (nominal + data) / span if span > 0 else None,
           "load_percent": 100.0 * (nominal / bitrate + data / rate) / span if span > 0 else None,
           "bitrate": bitrate, "data_bitrate": rate, "fd_frames": fd_frames, "span_s": span,
           "model": busload.load(N, n, sc.dt, bitrate, cdc=codec, data_bitrate=data_bitrate),
           # what the frames say of the run: its scenario and encoding, the ticks of its counters,
           # the master's frames
           "scenario": sc.name, "encoding": codec.encoding.describe(), "dt": sc.dt,
           "ticks": {"first": int(t0), "last": int(t1), "count": int(d)},
           "tail_window_ticks": [int(w), int(t1)],
           "master": {"sync": len(sync.ticks), "sync_counter_gaps": sync.gaps,
                      "reference": ref_got, "reference_expected": d * codec.reference_parts,
                      "reference_counter_gaps": sum(s.gaps for s in ref)}}
    return {"frames": frames, "rejected": dict(rejected), "agents": agents, "bus": bus,
            "_series": {"ticks": ticks, "yr": yr, "x1": x1}}


def _series(stream: _Stream, ticks: np.ndarray, k: int) -> np.ndarray:
    """Value k of the stream at each tick (NaN: not received, or "not available")."""
    out = np.full(len(ticks), np.nan)
    t0 = int(ticks[0]) if len(ticks) else 0
    for t, v in stream.ticks.items():
        if v is not None and 0 <= t - t0 < len(ticks):
            out[t - t0] = v[k]
    return out


def _nanmax(v: np.ndarray):
    v = v[np.isfinite(v)]
    return float(v.max()) if v.size else None


def _jumps(control: dict):
    """Jumps of the transmitted control between consecutive received ticks, or None (not on the bus)."""
    if not control:
        return None
    s = np.array([control[t] for t in sorted(control)])
    return int(np.count_nonzero(np.abs(np.diff(s)) > JUMP_THRESHOLD))


def _causes(rejected) -> str:
    return ", ".join(f"{k} {v}" for k, v in rejected.items() if v) or "none rejected"


def public(rep: dict) -> dict:
    """The JSON report (the decoded series left out)."""
    return {k: v for k, v in rep.items() if not k.startswith("_")}


def plot(rep: dict, path: str) -> None:
    """y_i and y_r, as decoded, against t = tick dt, into one PNG."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    s = rep["_series"]
    b = rep["bus"]
    t = s["ticks"] * b["dt"]
    fig = Figure(figsize=(8, 4.5))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    ax.plot(t, s["yr"], "k--", lw=1.2, label="$y_r$ (reference frames)")
    for a, x in zip(rep["agents"], s["x1"]):
        ax.plot(t, x, lw=1.0, label=f"$y_{a['id']}$ (agent {a['id']}'s state frames)")
    ax.set_xlabel("t = tick x dt (s)")
    ax.set_ylabel("output")
    ax.set_title(f"replay of a {b['scenario']} log: {rep['frames']} frames, ticks {b['ticks']['first']}.."
                 f"{b['ticks']['last']}", fontsize=10)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
