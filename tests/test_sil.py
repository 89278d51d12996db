"""Lockstep SIL: one process per agent. With no frame lost, SocketCAN, UDP
multicast and the in-process virtual bus give bit-for-bit the same run; the
frames on vcan0 interoperate with can-utils and cantools. UDP multicast runs
only inside a private network namespace (the netns_run fixture)."""
import json
import os
import pathlib
import re
import shutil
import subprocess
import sys
import threading
import time
from types import SimpleNamespace

import can
import numpy as np
import pytest

from pyfc import scenario
from pyfc.can.codec import Codec
from pyfc.can.faults import Faults
from pyfc.can.inprocess import run_virtual
from pyfc.can.node import LinkConfig
from pyfc.can.sil import run_sil

DBC = pathlib.Path(__import__("pyfc.can", fromlist=["x"]).__file__).parent / "pyfc_example1.dbc"
DURATION, DT = 2.0, 0.01
FD_DURATION = 1.0


@pytest.fixture(scope="module")
def virtual_run():
    sc = scenario.load("example1")
    return run_virtual(sc, int(DURATION / DT), DT, LinkConfig(), Faults())


@pytest.fixture(scope="module")
def virtual_run_fd():
    """example2: float32 values in CAN FD frames."""
    sc = scenario.load("example2")
    assert sc.can.fd
    return run_virtual(sc, int(FD_DURATION / DT), DT, LinkConfig(), Faults())


def assert_identical(a, b):
    for key in ("x", "u", "qu"):
        assert getattr(a, key).shape == getattr(b, key).shape
        assert np.array_equal(getattr(a, key), getattr(b, key)), key


def test_sil_over_udp_multicast_is_bit_identical_to_the_virtual_bus(netns_run, virtual_run, tmp_path):
    """The README's `pyfc sil example1 --bus udp_multicast` (the default IPv6 group), master and
    agent processes inside a private network namespace; its saved run against the virtual bus's."""
    out = netns_run([sys.executable, "-m", "pyfc.cli", "sil", "example1", "--bus", "udp_multicast",
                     "--duration", str(DURATION), "--wait", "20", "--json", "--out", tmp_path / "sil.npz"],
                    cwd=tmp_path)  # not the checkout: its pyfc/ has no compiled core
    assert out.returncode == 0, out.stderr
    m = json.loads(out.stdout)
    assert "failure" not in m and m["steps"] == int(DURATION / DT)
    assert m["bus"]["frames"]["ticks_with_missing_states"] == 0
    with np.load(tmp_path / "sil.npz") as f:
        sil = {key: f[key] for key in ("x", "u", "qu")}
    assert_identical(SimpleNamespace(**sil), virtual_run[0])


def test_sil_with_can_fd_frames_over_udp_multicast_is_bit_identical(netns_run, virtual_run_fd, tmp_path):
    """example2's float32 values travel in CAN FD frames (udp_multicast carries them)."""
    out = netns_run([sys.executable, "-m", "pyfc.cli", "sil", "example2", "--bus", "udp_multicast",
                     "--duration", str(FD_DURATION), "--wait", "20", "--json", "--out", tmp_path / "sil.npz"],
                    cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    m = json.loads(out.stdout)
    assert "failure" not in m and m["bus"]["frames"]["ticks_with_missing_states"] == 0 and m["bus"]["fd"]
    with np.load(tmp_path / "sil.npz") as f:
        sil = {key: f[key] for key in ("x", "u", "qu")}
    assert_identical(SimpleNamespace(**sil), virtual_run_fd[0])


def dropped_syncs(seed: int, loss: float, steps: int, frames_per_tick: int) -> list[int]:
    """The ticks whose SYNC the master's faults drop: its stream (seed, agent 0) draws once per
    frame, SYNC first, while nothing but loss is faulted (pyfc/can/faults.py)."""
    from pyfc._core import ffi, lib
    from pyfc.can.faults import rng
    r, rates, d = rng(seed, 0), Faults(loss=loss).rates(), ffi.new("pyfc_fault_draw *")
    out = []
    for k in range(steps):
        for f in range(frames_per_tick):
            lib.pyfc_faults_draw(r, rates, 8, d)
            if f == 0 and d.dropped:
                out.append(k)
    return out


def test_sil_recovers_from_lost_syncs_and_frames(netns_run, tmp_path):
    """1 % loss on every agent's frames and 2 % on the master's (SYNC and reference): no deadlock,
    even when the last tick's SYNC is lost; every agent counts exactly the SYNCs the master's
    fault stream dropped, and the loop stays bounded."""
    steps, loss = 150, 0.02
    n_ref = Codec(2, LinkConfig().encoding(scenario.load("example1"))).reference_parts
    seed = next(s for s in range(1000) if (lost := dropped_syncs(s, loss, steps, 1 + n_ref))
                and lost[-1] == steps - 1 and len(lost) >= 2)
    lost = dropped_syncs(seed, loss, steps, 1 + n_ref)
    out = netns_run([sys.executable, "-m", "pyfc.cli", "sil", "example1", "--bus", "udp_multicast",
                     "--duration", str(steps * DT), "--wait", "0.5", "--loss", "0.01", "--master-loss", str(loss),
                     "--seed", str(seed), "--json"], cwd=tmp_path, timeout=300)
    assert out.returncode == 0, out.stderr
    m = json.loads(out.stdout)
    assert "failure" not in m and m["steps"] == steps and m["bounded"]
    fr = m["bus"]["frames"]
    assert fr["master_dropped"] >= len(lost) and fr["master_sent"] == steps * (1 + n_ref)
    for a in fr["agents"]:
        assert a["rx"]["lost_sync_ticks"] == len(lost), (a["agent"], lost)
        assert a["tx"]["dropped"] > 0 or a["tx"]["sent"] > 0


def test_sil_paced_in_real_time_at_100_hz_for_60_s_over_udp_multicast(netns_run, tmp_path):
    """`pyfc sil example1 --realtime` for 60 s (6,000 ticks at dt = 0.01) inside a private
    namespace: it finishes bounded, reports each agent's deadline misses and jitter, and the load
    measured from the traffic can be no higher than the schedule allows (unpaced, the lockstep runs
    several times faster than real time here)."""
    T = 60.0
    out = netns_run([sys.executable, "-m", "pyfc.cli", "sil", "example1", "--bus", "udp_multicast",
                     "--duration", str(T), "--realtime", "--json"], cwd=tmp_path, timeout=400)
    assert out.returncode == 0, out.stderr
    m = json.loads(out.stdout)
    steps = int(T / DT)
    assert "failure" not in m and m["steps"] == steps and m["bounded"]
    rt, meas, model = m["realtime"], m["bus"]["measured"], m["bus"]
    assert rt["period_ms"] == pytest.approx(10.0) and 0 <= rt["overruns"] <= steps
    assert [a["agent"] for a in rt["agents"]] == [1, 2, 3]
    for a in rt["agents"]:
        assert 0 <= a["deadline_misses"] <= steps and 0 <= a["late_data_ticks"] <= steps
        assert a["step_latency_ms"]["median"] > 0 and a["sync_jitter_ms"]["max"] >= a["sync_jitter_ms"]["median"]
    # paced: tick k is not released before t0 + k dt, so the run spans at least (steps - 1) periods
    assert meas["paced"] and meas["seconds"] >= (steps - 1) * DT
    fr = m["bus"]["frames"]
    sent_states = sum(a["tx"]["sent"] for a in fr["agents"])
    assert sent_states >= meas["frames"] - fr["master_sent"] >= sent_states - 3 * 3  # the last tick's may be late
    assert meas["frames_per_s"] <= model["frames_per_s"] * steps / (steps - 1) * (1 + 1e-9)
    assert meas["load_percent"] <= model["load_percent"] * steps / (steps - 1) * (1 + 1e-9)
    assert fr["master_rejected"] == {"FC_E_CAN_ID": 0, "FC_E_CAN_DLC": 0, "FC_E_CAN_CRC": 0}


@pytest.mark.vcan
def test_sil_with_can_fd_frames_over_vcan0_is_bit_identical(vcan0_fd, virtual_run_fd):
    result, stats = run_sil("example2", f"socketcan:{vcan0_fd}", None, FD_DURATION, None, LinkConfig(), Faults(),
                            wait=20.0)
    assert result.failure is None and stats["ticks_with_missing_states"] == 0
    assert_identical(result, virtual_run_fd[0])


@pytest.mark.vcan
def test_sil_over_vcan0_is_bit_identical_to_the_virtual_bus(vcan0, virtual_run):
    result, stats = run_sil("example1", f"socketcan:{vcan0}", None, DURATION, None, LinkConfig(), Faults(), wait=20.0)
    assert result.failure is None
    assert stats["ticks_with_missing_states"] == 0
    assert_identical(result, virtual_run[0])
    sent = sum(a["tx"]["sent"] for a in stats["agents"])
    assert sent == 3 * int(DURATION / DT)
    # vcan0's own counter: the run's frames and nothing else (the closing SYNC included)
    assert stats["measured"]["interface"]["other_frames"] == 0
    assert stats["measured"]["frames"] + stats["master_closing_syncs"] == stats["measured"]["interface"]["frames_on_bus"]


@pytest.mark.vcan
def test_cli_sil_json_has_the_run_schema_and_frame_statistics(vcan0, tmp_path):
    out = subprocess.run([sys.executable, "-m", "pyfc.cli", "sil", "example1", "--bus", f"socketcan:{vcan0}",
                          "--duration", "0.5", "--json", "--wait", "20"], capture_output=True, text=True, timeout=600,
                         cwd=tmp_path)  # not the checkout: its pyfc/ has no compiled core
    assert out.returncode == 0, out.stderr
    m = json.loads(out.stdout)
    assert {"scenario", "quantizer", "dt", "steps", "agents", "total_jumps", "bounded", "bus"} <= set(m)
    assert m["steps"] == 50 and m["bounded"]
    assert m["bus"]["frames"]["master_sent"] == 2 * 50  # SYNC + one reference frame per tick


def _record(channel: str, path: pathlib.Path, stop: threading.Event):
    with can.Bus(interface="socketcan", channel=channel) as bus:
        writer = can.CanutilsLogWriter(str(path), channel=channel)
        while not stop.is_set():
            m = bus.recv(timeout=0.1)
            if m is not None:
                writer.on_message_received(m)
        writer.stop()


@pytest.mark.vcan
def test_candump_log_of_a_run_decodes_with_cantools(vcan0, tmp_path):
    log = tmp_path / "run.log"
    stop = threading.Event()
    rec = threading.Thread(target=_record, args=(vcan0, log, stop))
    rec.start()
    time.sleep(0.5)
    try:
        result, stats = run_sil("example1", f"socketcan:{vcan0}", None, 0.2, None, LinkConfig(), Faults(), wait=20.0)
    finally:
        time.sleep(0.5)
        stop.set()
        rec.join()
    assert result.failure is None
    decoded = subprocess.run([sys.executable, "-m", "cantools", "decode", "--single-line", str(DBC)],
                             stdin=log.open(), capture_output=True, text=True, timeout=300)
    assert decoded.returncode == 0, decoded.stderr
    lines = decoded.stdout.splitlines()
    for name in ("SYNC", "REFERENCE_0", "STATE_1_0", "STATE_2_0", "STATE_3_0"):
        # 20 ticks; the master closes the run with SYNC(20), repeated until every agent is done
        closes = stats["master_closing_syncs"] if name == "SYNC" else 0
        assert sum(name + "(" in line for line in lines) == 20 + closes, name
    # the first state of agent 1 is its initial state (0.6, 0.45), to half an lsb
    first = next(line for line in lines if "STATE_1_0(" in line)
    x1, x2 = (float(re.search(rf"{k}: ([-0-9.e]+)", first).group(1)) for k in ("x1", "x2"))
    lsb = scenario.load("example1").can.state.lsbs(2)
    assert abs(x1 - 0.6) <= lsb[0] / 2 and abs(x2 - 0.45) <= lsb[1] / 2


@pytest.mark.vcan
def test_a_frame_sent_with_cansend_reaches_the_agents_decoder(vcan0):
    if shutil.which("cansend") is None:
        pytest.skip("cansend not installed (can-utils)")
    codec = Codec(2, scenario.load("example1").can)
    frame = codec.state(2, [0.5, -0.25], 7)[0]
    with can.Bus(interface="socketcan", channel=vcan0) as bus:
        subprocess.run(["cansend", vcan0, f"{frame.arbitration_id:03X}#{frame.data.hex().upper()}"], check=True)
        got = bus.recv(timeout=10)
    d = codec.decode(got)
    assert (d.kind, d.agent, d.counter) == ("state", 2, 7)
    assert d.values == (0.5, -0.25)


@pytest.mark.vcan
def test_candump_shows_the_agents_frames(vcan0, tmp_path):
    if shutil.which("candump") is None:
        pytest.skip("candump not installed (can-utils)")
    dump = subprocess.Popen(["candump", "-L", vcan0], stdout=subprocess.PIPE, text=True)
    try:
        time.sleep(0.5)
        result, _ = run_sil("example1", f"socketcan:{vcan0}", None, 0.1, None, LinkConfig(), Faults(), wait=20.0)
        time.sleep(0.5)
    finally:
        dump.terminate()
        text = dump.communicate(timeout=10)[0]
    assert result.failure is None
    ids = {line.split()[2].split("#")[0] for line in text.splitlines() if "#" in line}
    assert {"080", "0F0", "101", "102", "103"} <= ids


@pytest.mark.vcan
def test_paced_sil_on_vcan0_measures_the_load_candump_sees(vcan0):
    """--realtime over vcan0 with candump -L recording: every frame the master tallies for its
    measured load is on the bus (candump sees it), and every frame on the bus is in the tally
    (the master hears the last states out before it closes). Inside the emulated VM the pacing itself means little (docs/can.md)."""
    if shutil.which("candump") is None:
        pytest.skip("candump not installed (can-utils)")
    dump = subprocess.Popen(["candump", "-L", vcan0], stdout=subprocess.PIPE, text=True)
    try:
        time.sleep(0.5)
        result, stats = run_sil("example1", f"socketcan:{vcan0}", None, 1.0, None, LinkConfig(), Faults(),
                                wait=2.0, realtime=True)
        time.sleep(0.5)
    finally:
        dump.terminate()
        text = dump.communicate(timeout=10)[0]
    assert result is not None and stats["measured"]["paced"]
    ids = [line.split()[2].split("#")[0] for line in text.splitlines() if "#" in line]
    protocol = [i for i in ids if i == "080" or i.startswith("0F") or i.startswith("1")]
    closes = stats["master_closing_syncs"]  # after the measured window
    seen = len(protocol) - closes
    assert seen == stats["measured"]["frames"], (seen, stats["measured"])
    assert stats["measured"]["frames"] >= stats["master_sent"]
    # the interface's own counter saw the same frames, and nothing else was on the bus
    assert stats["measured"]["interface"]["frames_on_bus"] == len(ids) == seen + closes
    assert stats["measured"]["interface"]["other_frames"] == 0
    assert len(stats["realtime"]["agents"]) == 3


# ------------------------------------------------------------ a bus that is not ours alone (issue 12)

def _flooded_sil(vcan0, cangen_args, duration, *more):
    """run_sil on vcan0 while cangen sends its frames (one cangen per argument list); returns
    (result, stats)."""
    if shutil.which("cangen") is None:
        pytest.skip("cangen not installed (can-utils)")
    gens = [subprocess.Popen(["cangen", vcan0, *a], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            for a in (cangen_args, *more)]
    try:
        time.sleep(0.3)
        assert all(g.poll() is None for g in gens), "cangen did not start"
        return run_sil("example1", f"socketcan:{vcan0}", None, duration, None, LinkConfig(), Faults(), wait=2.0)
    finally:
        for g in gens:
            g.terminate()
            g.wait(timeout=10)


@pytest.mark.vcan
def test_sil_under_a_foreign_flood_finishes_and_counts_it(vcan0):
    """cangen floods an ID outside the protocol (0x7FF, one frame per ms): the SIL's SocketCAN
    acceptance filter keeps it out of every process, so nothing is lost and the run is bit for bit
    the clean one."""
    steps = 50
    result, stats = _flooded_sil(vcan0, ["-g", "1", "-I", "7FF", "-L", "8"], steps * DT)
    assert result.failure is None and result.metrics()["bounded"]
    assert stats["ticks_with_missing_states"] == 0
    rx = [(a["rx"]["lost_sync_ticks"], a["rx"]["FC_E_CAN_ID"]) for a in stats["agents"]]
    # (a few flood frames may reach a socket between its bind and its filter: counted, and harmless)
    assert all(lost == 0 and foreign < 50 for lost, foreign in rx), rx
    # the filters kept the flood out of every process; the interface's counters saw it (cangen
    # sends about one frame per ms, and the run takes longer than `steps` ms)
    assert stats["measured"]["interface"]["other_frames"] > steps, stats["measured"]
    assert stats["master_rejected"]["FC_E_CAN_ID"] < 50
    clean = run_virtual(scenario.load("example1"), steps, DT, LinkConfig(), Faults())[0]
    assert_identical(result, clean)


@pytest.mark.vcan
def test_sil_with_random_payloads_on_a_used_id_finishes(vcan0):
    """cangen sends random payloads on agent 1's state ID (0x101): their CRCs fail and are counted
    (FC_E_CAN_CRC) by the agents that listen to agent 1, and the run finishes. (One payload in 256
    passes the public CRC-8 and may be used, or end the run early: without authentication that
    is the pre-emption weakness docs/can.md states; here only the finish is asserted.)"""
    result, stats = _flooded_sil(vcan0, ["-g", "5", "-I", "101", "-L", "8", "-D", "r"], 50 * DT)
    assert result is not None and len(stats["agents"]) == 3
    assert sum(a["rx"]["FC_E_CAN_CRC"] for a in stats["agents"]) > 0, stats["agents"]
    # every receiver heard (a subset of) the same cangen frames, which are the bus's other frames
    other = stats["measured"]["interface"]["other_frames"]
    assert max(a["rx"]["FC_E_CAN_CRC"] for a in stats["agents"]) <= other
    assert stats["master_rejected"]["FC_E_CAN_CRC"] <= other


@pytest.mark.vcan
def test_sil_under_two_floods_at_once_finishes(vcan0):
    """Both floods together (a foreign ID at 1 kHz and random payloads on 0x101): a flooded agent
    socket may drop the closing SYNC, so the master repeats it until every agent is done."""
    result, stats = _flooded_sil(vcan0, ["-g", "1", "-I", "7FF", "-L", "8"], 50 * DT,
                                 ["-g", "5", "-I", "101", "-L", "8", "-D", "r"])
    assert result is not None and len(stats["agents"]) == 3 and stats["master_closing_syncs"] >= 1
    assert stats["measured"]["interface"]["other_frames"] > 50


def test_sil_with_authenticated_frames_over_udp_multicast_is_bit_identical(netns_run, tmp_path):
    """The contract's `pyfc sil SCENARIO --bus udp_multicast --auth-key FILE --duration T --json`: every
    frame secured, the key handed to the agent processes through their environment; the run is the
    virtual bus's with the same key, bit for bit, and nothing fails its MAC."""
    from pyfc.can.auth import Auth

    key = bytes(range(16, 32))
    (tmp_path / "key.hex").write_text(key.hex() + "\n")
    sc = scenario.load("example1")
    ref, _ = run_virtual(sc, int(DURATION / DT), DT, LinkConfig(), Faults(), auth=Auth(key))
    work = tmp_path / "tmp"  # the SIL's work folder (its agents' config files and records) goes here
    work.mkdir()
    out = netns_run([sys.executable, "-m", "pyfc.cli", "sil", "example1", "--bus", "udp_multicast",
                     "--auth-key", tmp_path / "key.hex", "--duration", str(DURATION), "--wait", "20", "--json",
                     "--out", tmp_path / "sil.npz"], cwd=tmp_path, env={**os.environ, "TMPDIR": str(work)})
    assert out.returncode == 0, out.stderr
    assert key.hex() not in out.stdout + out.stderr
    written = [p for p in work.rglob("*") if p.is_file()]
    assert any(p.suffix == ".json" for p in written)  # the agents' configs: without the key
    assert not any(key.hex() in p.read_bytes().decode("latin-1") or key in p.read_bytes() for p in written)
    m = json.loads(out.stdout)
    assert "failure" not in m and m["bus"]["auth"] == {"mac": "AES-128-CMAC", "mac_bytes": 8}
    assert m["bus"]["frames"]["ticks_with_missing_states"] == 0
    assert all(a["rx"]["FC_E_AUTH"] == 0 and a["rx"]["sync"] >= int(DURATION / DT)
               for a in m["bus"]["frames"]["agents"])
    with np.load(tmp_path / "sil.npz") as f:
        sil = {k: f[k] for k in ("x", "u", "qu")}
    assert_identical(SimpleNamespace(**sil), ref)
