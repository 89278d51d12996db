"""`pyfc replay LOG --scenario S` (pyfc/can/replay.py): a recorded bus log decoded by the C codec.

(1) Logs written by python-can's writers (.log, .asc, .blf, .trc, .csv) of an in-process
`pyfc run --bus virtual` run, heard by one more node on its virtual bus: the decoded tail error
against the run's own arrays, rounded independently to the encoding. (2) A log of frames packed
by the Codec with known values and injected faults, each counted exactly, over 600 ticks (the
8-bit counters wrap twice). (3) In the VM: candump -L records `pyfc sil ... --bus
socketcan:vcan0`, and the replay matches the SIL's own JSON. (4) Bad input: one line, exit 2.
"""
import importlib.util
import json
import math
import shutil
import struct
import subprocess
import sys
import time
import uuid
from unittest import mock

import can
import numpy as np
import pytest

from pyfc import scenario
from pyfc.can import inprocess
from pyfc.can.codec import Codec
from pyfc.can.faults import Faults
from pyfc.can.node import LinkConfig
from pyfc.can.replay import replay
from pyfc.cli import main

CAUSES = {"FC_E_CAN_ID", "FC_E_CAN_DLC", "FC_E_CAN_CRC", "FC_E_AUTH", "foreign", "duplicate", "stale", "out_of_range"}


def bits_classic(dlc: int, extended: bool = False) -> int:
    """Worst-case bits of a classic data frame (docs/can.md, the bus model: canbusload's count);
    a 29-bit ID adds 20 bits, 20 of them stuffed."""
    fixed, stuffed = (67, 54) if extended else (47, 34)
    return fixed + 8 * dlc + (stuffed + 8 * dlc - 1) // 4


def recorded_virtual_run(name: str, steps: int, auth=None):
    """`pyfc run NAME --bus virtual` for `steps` ticks, with one more node on its virtual bus that
    hears every frame (the run's channel name is its uuid's: fixed here); auth: its Auth."""
    sc = scenario.load(name)
    fixed = uuid.UUID(int=0x5EED)
    bus = can.Bus(interface="virtual", channel=f"pyfc-{fixed.hex[:8]}", protocol=can.CanProtocol.CAN_FD)
    try:
        with mock.patch.object(inprocess.uuid, "uuid4", return_value=fixed):
            result, _ = inprocess.run_virtual(sc, steps, sc.dt, LinkConfig(), Faults(), auth=auth)
        msgs = []
        while (m := bus.recv(timeout=0)) is not None:
            msgs.append(m)
    finally:
        bus.shutdown()
    return sc, result, msgs


def write(path, msgs):
    with can.Logger(str(path)) as log:
        for m in msgs:
            log.on_message_received(m)
    return path


def replay_cli(capsys, *argv):
    rc = main(["replay", *map(str, argv), "--json"])
    out, err = capsys.readouterr()
    assert rc == 0, err
    return json.loads(out), err


def rounded(v, lsb):
    """round() of the C codec: to the nearest count, halves away from zero."""
    return np.sign(v) * np.floor(np.abs(v) / lsb + 0.5) * lsb


@pytest.fixture(scope="module")
def example1_run():
    return recorded_virtual_run("example1", 300)  # 300 ticks: the counters wrap


@pytest.fixture(scope="module")
def example2_run():
    return recorded_virtual_run("example2", 120)  # float32 in CAN FD frames


# ------------------------------------------------------------------ (1) python-can's writers

def test_an_authenticated_log_replays_with_its_key_from_any_starting_tick(example1_run, tmp_path, capsys):
    """A run with every frame secured (--auth-key): with the key, the replay is the plain run's
    (authentication changes no value); its first SYNC's MAC sets the clock, so a log that starts
    mid-run (past a counter wrap) still gets its ticks right. Without the key the secured
    frames are not the plain layout's; with a wrong key every frame fails its MAC."""
    from pyfc.can.auth import Auth

    key = bytes(range(100, 116))
    (tmp_path / "key.hex").write_text(key.hex())
    (tmp_path / "wrong.hex").write_text(bytes(16).hex())
    sc, result, msgs = recorded_virtual_run("example1", 300, auth=Auth(key))
    assert len(msgs) == 300 * 5 and all(m.is_fd for m in msgs)
    plain, _ = replay_cli(capsys, write(tmp_path / "plain.log", example1_run[2]), "--scenario", "example1")
    m, _ = replay_cli(capsys, write(tmp_path / "auth.log", msgs), "--scenario", "example1",
                      "--auth-key", tmp_path / "key.hex")
    assert m["rejected"] == dict.fromkeys(CAUSES, 0) and m["bus"]["ticks"] == plain["bus"]["ticks"]
    assert [a["tail_max_abs_error"] for a in m["agents"]] == [a["tail_max_abs_error"] for a in plain["agents"]]
    # from tick 270's states on: the first SYNC is tick 271's (counter 15: only its MAC tells 271 from
    # 15), and tick 270's states before it are stale
    late, _ = replay_cli(capsys, write(tmp_path / "late.log", msgs[5 * 270 + 2:]), "--scenario", "example1",
                         "--auth-key", tmp_path / "key.hex")
    assert late["bus"]["ticks"] == {"first": 271, "last": 299, "count": 29}
    assert late["rejected"] == {**dict.fromkeys(CAUSES, 0), "stale": 3}
    rc = main(["replay", str(tmp_path / "auth.log"), "--scenario", "example1", "--json"])
    assert rc == 2 and "none of its 1500 frames" in capsys.readouterr().err
    rc = main(["replay", str(tmp_path / "auth.log"), "--scenario", "example1", "--json",
               "--auth-key", str(tmp_path / "wrong.hex")])
    assert rc == 2 and "FC_E_AUTH 1500" in capsys.readouterr().err



@pytest.mark.parametrize("suffix", [".log", ".asc", ".blf", ".trc", ".csv", ".log.gz"])
def test_a_logged_virtual_run_replays_to_its_own_tail_error(example1_run, tmp_path, capsys, suffix):
    sc, result, msgs = example1_run
    steps, N = result.steps, sc.n_agents
    assert len(msgs) == steps * 5  # SYNC, one reference frame, three states per tick
    m, err = replay_cli(capsys, write(tmp_path / f"run{suffix}", msgs), "--scenario", "example1")
    assert set(m) == {"frames", "rejected", "agents", "bus"}  # the contract
    assert m["frames"] == len(msgs) and m["rejected"] == dict.fromkeys(CAUSES, 0)
    assert m["bus"]["ticks"] == {"first": 0, "last": steps - 1, "count": steps}
    w = math.floor(0.9 * steps)
    assert m["bus"]["tail_window_ticks"] == [w, steps - 1]
    # independently: the run's exact x_1 rounded as int24 at the scenario's lsb, y_r (= 2) as int16
    lsb_x, lsb_r = sc.can.state.lsbs(2)[0], sc.can.reference.lsbs(3)[0]
    x1 = rounded(result.x[:steps, :, 0], lsb_x)
    yr = rounded(result.yr[:steps], lsb_r)
    expected = np.max(np.abs(x1 - yr[:, None])[w:], axis=0)
    run_tail = [a["tail_max_abs_error"] for a in result.metrics()["agents"]]
    for i, a in enumerate(m["agents"]):
        assert a["id"] == i + 1
        assert a["tail_max_abs_error"] == pytest.approx(expected[i], abs=1e-12)
        # the run's own metric counts one more state, x(t_steps), that no frame carries
        e_last = abs(result.x[steps, i, 0] - result.yr[steps])
        assert max(a["tail_max_abs_error"], e_last) == pytest.approx(run_tail[i], abs=lsb_x / 2 + 1e-12)
        assert a["jumps"] is None  # the control is not on the bus
        assert (a["frames"], a["expected"], a["lost"], a["loss"], a["counter_gaps"]) == (steps, steps, 0, 0.0, 0)
    assert m["bus"]["master"]["sync"] == steps and m["bus"]["master"]["reference"] == steps
    # the load from the log's timestamps: 65 bits per SYNC, 135 per DLC 8 frame
    span = max(x.timestamp for x in msgs) - min(x.timestamp for x in msgs)
    bits = steps * (bits_classic(1) + 4 * bits_classic(8))
    assert (bits_classic(1), bits_classic(8)) == (65, 135)
    b = m["bus"]
    assert b["span_s"] == pytest.approx(span, abs=2e-5)  # the formats keep microseconds (or better)
    assert b["frames_per_s"] == pytest.approx(len(msgs) / span, rel=1e-3)
    assert b["load_percent"] == pytest.approx(100 * bits / span / 1e6, rel=1e-3)
    assert b["model"]["load_percent"] == pytest.approx(6.05)


@pytest.mark.parametrize("suffix", [".log", ".asc", ".blf"])  # python-can's .trc writer has no CAN FD
def test_can_fd_frames_replay_with_the_data_bit_rate(example2_run, tmp_path, capsys, suffix):
    sc, result, msgs = example2_run
    steps = result.steps
    m, _ = replay_cli(capsys, write(tmp_path / f"run{suffix}", msgs), "--scenario", "example2",
                      "--data-bitrate", "4000000")
    assert m["frames"] == len(msgs) == 5 * steps and m["rejected"] == dict.fromkeys(CAUSES, 0)
    w = math.floor(0.9 * steps)
    f32 = lambda v: np.asarray(v, dtype=np.float32).astype(np.float64)  # noqa: E731
    expected = np.max(np.abs(f32(result.x[:steps, :, 0]) - f32(result.yr[:steps])[:, None])[w:], axis=0)
    for i, a in enumerate(m["agents"]):
        assert a["tail_max_abs_error"] == pytest.approx(expected[i], abs=1e-15)
        assert a["lost"] == 0
    # per tick: SYNC 65 bits; the reference (20 bytes) 34 + 238 and each state (16 bytes) 34 + 193, the
    # data phase at 4 Mbit/s (docs/can.md's figures for these frames)
    span = max(x.timestamp for x in msgs) - min(x.timestamp for x in msgs)
    share = steps * ((65 + 34 + 3 * 34) / 1e6 + (238 + 3 * 193) / 4e6)
    assert m["bus"]["fd_frames"] == 4 * steps
    assert m["bus"]["load_percent"] == pytest.approx(100 * share / span, rel=1e-3)
    assert m["bus"]["model"]["load_percent"] == pytest.approx(4.0525)
    # without the bit-rate switch the data phase runs at the nominal rate: 65 + 272 + 3 x 227 bits a tick
    plain = [can.Message(timestamp=x.timestamp, arbitration_id=x.arbitration_id, is_extended_id=False,
                         is_fd=x.is_fd, bitrate_switch=False, data=x.data) for x in msgs]
    m, _ = replay_cli(capsys, write(tmp_path / f"plain{suffix}", plain), "--scenario", "example2",
                      "--data-bitrate", "4000000")
    assert m["bus"]["load_percent"] == pytest.approx(100 * steps * (65 + 272 + 3 * 227) / 1e6 / span, rel=1e-3)
    assert m["agents"][0]["lost"] == 0


# ------------------------------------------------------------------ (2) known values, injected faults

STEPS, DT = 600, 0.01
LSB_X, LSB_R = 2.0**-20, 2.0**-12


def known_run():
    """example1's frames for 600 ticks with values chosen on the encodings' grids: y_r(k) a slow sine
    in int16 counts, x_1 of agent i = y_r + e_i(k) with e_i a known count pattern of int24."""
    k = np.arange(STEPS)
    yr = np.round(1.5 * np.sin(0.004 * k) / LSB_R) * LSB_R
    e = np.stack([((k * (37 + 6 * i) + 11 * i) % 1001 - 500) * 3 * LSB_X for i in range(3)], axis=1)
    x1 = yr[:, None] + e
    x2 = np.round(np.cos(0.01 * k) / LSB_X)[:, None] * LSB_X + np.zeros((1, 3))
    return yr, x1, x2


def frames_of(codec, yr, x1, x2, skip=()):
    """[(tick, kind, agent, msg)] in the SIL's order per tick: SYNC, reference, agents 1..3."""
    out = []
    for k in range(STEPS):
        for kind, a, msgs in (("sync", 0, [codec.sync(k)]), ("reference", 0, codec.reference([yr[k], 0, 0], k)),
                              *(("state", i + 1, codec.state(i + 1, [x1[k, i], x2[k, i]], k)) for i in range(3))):
            if (kind, a, k) not in skip:
                out += [(k, kind, a, m) for m in msgs]
    return out


def stamp(frames):
    msgs = []
    for j, (k, _, _, m) in enumerate(frames):
        m.timestamp = 1000.0 + j * 1e-3  # one frame per ms
        msgs.append(m)
    return msgs


def test_known_values_and_every_injected_fault_are_counted_exactly(tmp_path, capsys):
    sc = scenario.load("example1")
    codec = Codec(2, sc.can)
    yr, x1, x2 = known_run()
    lost2 = [100, 101, 102, 400, 595]  # agent 2's frames dropped: counter gaps 3 + 1 + 1
    lost3 = [599]  # agent 3's last: lost, but no gap follows it
    lost_sync = [300, 301, 302]
    skip = {("state", 2, k) for k in lost2} | {("state", 3, k) for k in lost3} | {("sync", 0, k) for k in lost_sync}
    frames = frames_of(codec, yr, x1, x2, skip)
    # agent 1 at tick 590 sends x_1 = 100: beyond int24's +-8, "not available"
    at = next(j for j, f in enumerate(frames) if f[1:3] == ("state", 1) and f[0] == 590)
    frames[at] = (590, "state", 1, codec.state(1, [100.0, 0.0], 590)[0])
    extra = []  # (insert before the frame of tick k, kind, agent) -> injected message
    for k in (10, 200, 350, 560, 570, 580, 597):  # a copy of agent 1's frame with one flipped bit, before it
        good = codec.state(1, [x1[k, 0], x2[k, 0]], k)[0]
        data = bytearray(good.data)
        data[k % 6] ^= 1 << (k % 8)
        extra.append((k, "state", 1, can.Message(arbitration_id=good.arbitration_id, is_extended_id=False,
                                                 data=bytes(data))))
    for k in (5, 250, 260, 500):  # other nodes' traffic: an 11-bit ID outside the protocol
        extra.append((k, "sync", 0, can.Message(arbitration_id=0x7FF, is_extended_id=False, data=b"\x01" * 8)))
    for k in (7, 8):  # 29-bit IDs
        extra.append((k, "sync", 0, can.Message(arbitration_id=0x18FEF100, is_extended_id=True, data=b"\x02" * 8)))
    extra.append((9, "sync", 0, can.Message(arbitration_id=0x101, is_extended_id=False, is_remote_frame=True, dlc=8)))
    short = codec.state(3, [x1[20, 2], x2[20, 2]], 20)[0]  # DLC 7: wrong length
    extra.append((20, "state", 3, can.Message(arbitration_id=short.arbitration_id, is_extended_id=False,
                                              data=short.data[:7])))
    extra.append((30, "sync", 0, codec.state(7, [0.0, 0.0], 30)[0]))  # a good frame of agent 7: not in the network
    for j, (k, kind, a) in enumerate(((40, "state", 2), (41, "state", 2), (42, "state", 2))):
        extra.append((k, kind, a, None))  # duplicates, after the genuine frame
    # a second copy of agent 1's state at tick 585 (tail window) with other values: the first copy wins
    forged = codec.state(1, [yr[585] + 5.0, 0.0], 585)[0]
    for k, kind, a, m in extra:
        j = next(j for j, f in enumerate(frames) if f[0] == k and f[1] == kind and f[2] == a)
        if m is None:
            frames.insert(j + 1, (k, kind, a, frames[j][3].__copy__()))
        else:
            frames.insert(j, (k, kind, a, m))
    j = next(j for j, f in enumerate(frames) if f[0] == 585 and f[1:3] == ("state", 1))
    frames.insert(j + 1, (585, "state", 1, forged))
    msgs = stamp(frames)
    m, _ = replay_cli(capsys, write(tmp_path / "faults.log", msgs), "--scenario", "example1")

    assert m["frames"] == len(msgs) == STEPS * 5 - len(skip) + len(extra) + 1
    assert m["rejected"] == {"FC_E_CAN_CRC": 7, "FC_E_CAN_ID": 4 + 2 + 1, "FC_E_CAN_DLC": 1, "FC_E_AUTH": 0, "foreign": 1,
                             "duplicate": 3 + 1, "stale": 0, "out_of_range": 1}
    b = m["bus"]
    assert b["ticks"] == {"first": 0, "last": STEPS - 1, "count": STEPS}  # over two counter wraps
    assert b["master"]["sync"] == STEPS - 3 and b["master"]["sync_counter_gaps"] == 3
    assert b["master"]["reference"] == STEPS and b["master"]["reference_counter_gaps"] == 0
    lost = {1: [], 2: lost2, 3: lost3}
    w = math.floor(0.9 * STEPS)
    for i, a in enumerate(m["agents"]):
        have = np.ones(STEPS, bool)
        have[lost[i + 1]] = False
        if i == 0:
            have[590] = False  # "not available"
        err = np.abs(x1[:, i] - yr)
        assert a["tail_max_abs_error"] == pytest.approx(np.max(err[w:][have[w:]]), abs=1e-12)
        assert a["final_abs_error"] == pytest.approx(err[np.flatnonzero(have)[-1]], abs=1e-12)
        assert a["lost"] == len(lost[i + 1]) and a["expected"] == STEPS
        assert a["loss"] == pytest.approx(len(lost[i + 1]) / STEPS)
        assert a["ticks_with_error"] == int(have.sum())
        assert a["out_of_range"] == (1 if i == 0 else 0)
    assert [a["counter_gaps"] for a in m["agents"]] == [0, 5, 0]
    # the load: every frame's bits, the injected ones included, over the span of 1 ms per frame
    bits = sum(bits_classic(0 if x.is_remote_frame else x.dlc, x.is_extended_id) for x in msgs)
    span = (len(msgs) - 1) * 1e-3
    assert b["span_s"] == pytest.approx(span)
    assert b["bits_per_s"] == pytest.approx(bits / span)
    assert b["load_percent"] == pytest.approx(100 * bits / span / 1e6)
    assert b["frames_per_s"] == pytest.approx(len(msgs) / span)
    # --bitrate scales the load, nothing else
    m2, _ = replay_cli(capsys, tmp_path / "faults.log", "--scenario", "example1", "--bitrate", "500000")
    assert m2["bus"]["load_percent"] == pytest.approx(2 * b["load_percent"])
    assert m2["agents"] == m["agents"]


def test_ticks_from_the_data_counters_alone_and_a_log_that_starts_mid_run(tmp_path, capsys):
    """No SYNC at all, and the first 200 ticks not recorded: the ticks come from the state and
    reference counters (the first one's counter is its tick: 200 mod 256 = 200), and wrap on."""
    sc = scenario.load("example1")
    codec = Codec(2, sc.can)
    yr, x1, x2 = known_run()
    frames = [f for f in frames_of(codec, yr, x1, x2) if f[1] != "sync" and f[0] >= 200]
    m, _ = replay_cli(capsys, write(tmp_path / "nosync.log", stamp(frames)), "--scenario", "example1")
    assert m["bus"]["ticks"] == {"first": 200, "last": STEPS - 1, "count": STEPS - 200}
    assert m["bus"]["master"]["sync"] == 0 and m["rejected"] == dict.fromkeys(CAUSES, 0)
    w = 200 + math.floor(0.9 * (STEPS - 200))
    for i, a in enumerate(m["agents"]):
        assert a["tail_max_abs_error"] == pytest.approx(np.max(np.abs(x1[w:, i] - yr[w:])), abs=1e-12)
        assert a["lost"] == 0


def test_frames_before_the_first_sync_cannot_set_the_clock(tmp_path, capsys):
    """Another node's frames with a valid check before the master's first SYNC (random payloads
    pass CRC-8 one time in 256): a state of agent 1 with counter 134 and a reference with counter
    77. The ticks still start at SYNC(0); the two land before it, as stale, and change nothing."""
    sc = scenario.load("example1")
    codec = Codec(2, sc.can)
    yr, x1, x2 = known_run()
    clean = frames_of(codec, yr, x1, x2)
    forged = [(0, "", 0, codec.state(1, [7.0, 7.0], 134)[0]), (0, "", 0, codec.reference([5.0, 0.0, 0.0], 77)[0])]
    m0, _ = replay_cli(capsys, write(tmp_path / "clean.log", stamp(clean)), "--scenario", "example1")
    m, _ = replay_cli(capsys, write(tmp_path / "forged.log", stamp(forged + clean)), "--scenario", "example1")
    assert m["bus"]["ticks"] == {"first": 0, "last": STEPS - 1, "count": STEPS}
    assert m["rejected"] == {**dict.fromkeys(CAUSES, 0), "stale": 2}
    assert m["agents"] == m0["agents"]


def test_a_control_frame_would_fill_the_jumps(tmp_path, capsys, monkeypatch):
    """No frame carries q(u) today, so jumps are null; a decoder that knows an actuator frame (here
    a stand-in on ID 0x0E1: agent, counter, float32 q(u)) fills them, counted as `pyfc run`
    counts (|s_k - s_(k-1)| > 1e-6), and only for the agent that sends it."""
    from pyfc.can.codec import Decoded
    decode = Codec.decode

    def with_control(self, msg):
        if msg.arbitration_id == 0x0E1:
            return Decoded("control", msg.data[0], 0, msg.data[1], struct.unpack("<f", msg.data[2:6]))
        return decode(self, msg)

    sc = scenario.load("example1")
    codec = Codec(2, sc.can)
    yr, x1, x2 = known_run()
    levels = (0.125, 0.25, -0.5)
    s = [levels[k // 7 % 3] if k < 300 else levels[0] for k in range(STEPS)]  # a step every 7 ticks, then held
    frames = frames_of(codec, yr, x1, x2)
    out = []
    for f in frames:
        out.append(f)
        if f[1:3] == ("state", 1):
            out.append((f[0], "control", 1, can.Message(arbitration_id=0x0E1, is_extended_id=False,
                                                        data=bytes([1, f[0] & 0xFF]) + struct.pack("<f", s[f[0]]))))
    log = write(tmp_path / "control.log", stamp(out))
    m, _ = replay_cli(capsys, log, "--scenario", "example1")
    assert [a["jumps"] for a in m["agents"]] == [None] * 3 and m["rejected"]["FC_E_CAN_ID"] == STEPS
    monkeypatch.setattr(Codec, "decode", with_control)
    m, _ = replay_cli(capsys, log, "--scenario", "example1")
    expected = int(np.count_nonzero(np.abs(np.diff(s)) > 1e-6))
    assert expected == 42  # the steps at 7, 14, ..., 294; ticks 294..599 hold levels[0]
    assert [a["jumps"] for a in m["agents"]] == [expected, None, None]


def test_the_api_reports_the_same_as_the_cli(tmp_path, capsys, example1_run):
    sc, _, msgs = example1_run
    rep = replay(msgs, sc)
    m, _ = replay_cli(capsys, write(tmp_path / "a.log", msgs), "--scenario", "example1")
    assert [a["tail_max_abs_error"] for a in rep["agents"]] == [a["tail_max_abs_error"] for a in m["agents"]]
    assert np.array_equal(rep["_series"]["ticks"], np.arange(len(msgs) // 5))


def test_the_wrong_scenario_rejects_the_state_frames_and_says_so(example2_run, tmp_path, capsys):
    """example2's float32 FD frames read as example1's int24: SYNC decodes, every state and
    reference frame fails its length check, and stderr warns."""
    _, result, msgs = example2_run
    rc = main(["replay", str(write(tmp_path / "fd.log", msgs)), "--scenario", "example1", "--json"])
    out, err = capsys.readouterr()
    m = json.loads(out)
    assert rc == 0 and m["rejected"]["FC_E_CAN_DLC"] == 4 * result.steps
    assert all(a["frames"] == 0 and a["tail_max_abs_error"] is None for a in m["agents"])
    assert "no state frame" in err and "--scenario" in err


def test_plot_draws_the_decoded_outputs(example1_run, tmp_path, capsys):
    pytest.importorskip("matplotlib")
    _, _, msgs = example1_run
    png = tmp_path / "replay.png"
    rc = main(["replay", str(write(tmp_path / "a.log", msgs)), "--scenario", "example1", "--plot", str(png)])
    out, err = capsys.readouterr()
    assert rc == 0 and "tail max" in out
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000
    assert f"wrote {png}" in err


# ------------------------------------------------------------------ (4) bad input

def refused(capsys, *argv) -> str:
    rc = main(["replay", *map(str, argv)])
    out, err = capsys.readouterr()
    assert rc == 2 and out == "", (rc, out, err)
    assert err.count("\n") == 1 and err.startswith("pyfc: error: "), err
    return err


def test_bad_logs_are_refused_with_one_line(tmp_path, capsys):
    assert "no such file" in refused(capsys, tmp_path / "none.log", "--scenario", "example1")
    assert "is a directory" in refused(capsys, tmp_path, "--scenario", "example1")
    (tmp_path / "x.xyz").write_text("(1.0) vcan0 080#00\n")
    err = refused(capsys, tmp_path / "x.xyz", "--scenario", "example1")
    assert "LOG" in err and "unknown log format '.xyz'" in err and ".log" in err and ".blf" in err
    (tmp_path / "noext").write_text("")
    assert "(no suffix)" in refused(capsys, tmp_path / "noext", "--scenario", "example1")
    (tmp_path / "empty.log").write_text("")
    assert "LOG" in refused(capsys, tmp_path / "empty.log", "--scenario", "example1")
    assert "no frames in the log" in refused(capsys, tmp_path / "empty.log", "--scenario", "example1")
    (tmp_path / "other.log").write_text("(1.000000) vcan0 7FF#0102\n(1.001000) vcan0 223#\n"
                                        "(1.002000) vcan0 18FEF100#0102030405060708\n")
    err = refused(capsys, tmp_path / "other.log", "--scenario", "example1")
    assert "none of its 3 frames is a frame of the protocol" in err and "FC_E_CAN_ID 3" in err
    (tmp_path / "junk.blf").write_bytes(b"XXXX" * 40)  # not a BLF header
    assert "cannot read it as a .blf log" in refused(capsys, tmp_path / "junk.blf", "--scenario", "example1")
    if importlib.util.find_spec("asammdf") is None:  # .mf4 is LogReader's, with an optional package
        (tmp_path / "x.mf4").write_bytes(b"MDF     4.10    ")
        assert "asammdf" in refused(capsys, tmp_path / "x.mf4", "--scenario", "example1")
    (tmp_path / "junk.log").write_text("this is not a candump line\n")
    assert "cannot read it as a .log log" in refused(capsys, tmp_path / "junk.log", "--scenario", "example1")


def test_bad_options_are_refused_before_the_log_is_read(tmp_path, capsys, monkeypatch):
    log = tmp_path / "a.log"
    log.write_text("(1.000000) vcan0 080#00\n")
    err = refused(capsys, log, "--scenario", "example1", "--plot", tmp_path / "missing" / "f.png")
    assert "--plot" in err and "does not exist" in err
    assert "--plot" in refused(capsys, log, "--scenario", "example1", "--plot", tmp_path)
    assert "no-such-scenario" in refused(capsys, log, "--scenario", "no-such-scenario")
    err = refused(capsys, log, "--scenario", "order4-ring", "--reference-encoding", "int24")  # 5 values
    assert "--reference-encoding" in err and "FC_E_CAN_VALUES" in err
    with monkeypatch.context() as mp:
        mp.setitem(sys.modules, "matplotlib", None)  # not installed: import fails
        err = refused(capsys, log, "--scenario", "example1", "--plot", tmp_path / "f.png")
        assert "pip install 'pyfc[plot]'" in err and not (tmp_path / "f.png").exists()
    with pytest.raises(SystemExit) as exc:
        main(["replay", str(log)])
    assert exc.value.code == 2
    assert "--scenario" in capsys.readouterr().err


def test_the_pyfc_command_replays_a_log(example1_run, tmp_path):
    """The installed entry point (PATH=venv/bin), its exit codes and its JSON on stdout."""
    exe = shutil.which("pyfc")
    if exe is None:
        pytest.skip("the pyfc command is not on PATH")
    _, _, msgs = example1_run
    log = write(tmp_path / "a.log", msgs)
    out = subprocess.run([exe, "replay", str(log), "--scenario", "example1", "--json"], capture_output=True,
                         text=True, cwd=tmp_path, timeout=120)
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout)["frames"] == len(msgs) == len(log.read_text().splitlines())
    bad = subprocess.run([exe, "replay", str(tmp_path / "a.trc.zip"), "--scenario", "example1"],
                         capture_output=True, text=True, cwd=tmp_path, timeout=120)
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1


# ------------------------------------------------------------------ (3) candump in the VM

@pytest.mark.vcan
def test_a_candump_log_of_the_sil_replays_to_the_sils_own_metrics(vcan0, tmp_path, capsys):
    if shutil.which("candump") is None:
        pytest.skip("candump not installed (can-utils)")
    log = tmp_path / "sil.log"
    steps = 200
    with log.open("w") as f:
        dump = subprocess.Popen(["candump", "-L", vcan0], stdout=f)
        try:
            time.sleep(0.5)  # candump binds its socket
            out = subprocess.run([sys.executable, "-m", "pyfc.cli", "sil", "example1", "--bus", f"socketcan:{vcan0}",
                                  "--duration", "2", "--wait", "20", "--json", "--out", str(tmp_path / "sil.npz")],
                                 capture_output=True, text=True, timeout=600, cwd=tmp_path)
            time.sleep(0.5)
        finally:
            dump.terminate()
            dump.wait(timeout=10)
    assert out.returncode == 0, out.stderr
    sil = json.loads(out.stdout)
    assert sil["steps"] == steps and sil["bus"]["frames"]["ticks_with_missing_states"] == 0
    lines = log.read_text().splitlines()
    # the master closes the run with SYNC(steps), repeated every 0.5 s until every agent is done
    closes = sil["bus"]["frames"]["master_closing_syncs"]
    assert len(lines) == 5 * steps + closes
    m, _ = replay_cli(capsys, log, "--scenario", "example1")
    assert m["frames"] == len(lines) and m["rejected"] == {**dict.fromkeys(CAUSES, 0), "duplicate": closes - 1}
    assert m["bus"]["ticks"] == {"first": 0, "last": steps - 1, "count": steps}
    assert m["bus"]["master"]["sync"] == steps + 1
    with np.load(tmp_path / "sil.npz") as f:
        x, yr = f["x"], f["yr"]
    lsb = scenario.load("example1").can.state.lsbs(2)[0]
    w = math.floor(0.9 * steps)
    for i, (a, s) in enumerate(zip(m["agents"], sil["agents"])):
        assert a["lost"] == 0 and a["counter_gaps"] == 0
        err = np.abs(x[:, i, 0] - yr)
        # the frames' states against the SIL's own record, to the encoding's resolution ...
        assert a["tail_max_abs_error"] == pytest.approx(np.max(err[w:steps]), abs=lsb / 2 + 1e-12)
        # ... and the SIL's JSON: its tail has one more state, x(t_steps), which no frame carries
        assert max(a["tail_max_abs_error"], err[steps]) == pytest.approx(s["tail_max_abs_error"],
                                                                         abs=lsb / 2 + 1e-12)
    assert m["bus"]["frames_per_s"] > 0 and m["bus"]["load_percent"] > 0
