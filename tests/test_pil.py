"""Processor-in-the-loop (issue 13, docs/pil.md).

The firmware's slcan port (c_core/examples/firmware/fw_slcan.c) is checked
against python-can's own slcan interface: the same protocol code built for the
host (slcan_host) behind a TCP socket, opened as interface="slcan",
channel="socket://127.0.0.1:PORT", as `pyfc pil` opens QEMU's UART.
"""
import os
import shutil
import socket
import subprocess
import threading
from pathlib import Path

import can
import pytest

FW = Path(__file__).resolve().parent.parent / "c_core" / "examples" / "firmware"


@pytest.fixture(scope="module")
def slcan_host(tmp_path_factory):
    if not shutil.which("gcc") or not shutil.which("make"):
        pytest.skip("needs gcc and make")
    b = tmp_path_factory.mktemp("slcan")
    subprocess.run(["make", "-s", "-C", str(FW), f"B={b}", f"{b}/slcan_host"], check=True, capture_output=True)
    return b / "slcan_host"


class Device:
    """slcan_host behind a TCP listener on 127.0.0.1 (one connection), like QEMU's -serial tcp:...,server."""

    def __init__(self, exe):
        self.srv = socket.socket()
        self.srv.bind(("127.0.0.1", 0))
        self.srv.listen(1)
        self.port = self.srv.getsockname()[1]
        self.proc = subprocess.Popen([str(exe)], stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        self.thread = threading.Thread(target=self._serve, daemon=True)
        self.thread.start()

    def _serve(self):
        conn, _ = self.srv.accept()
        out = threading.Thread(target=self._pump_out, args=(conn,), daemon=True)
        out.start()
        while True:
            data = conn.recv(4096)
            if not data:
                break
            self.proc.stdin.write(data)
            self.proc.stdin.flush()
        self.proc.stdin.close()
        out.join(5)
        conn.close()

    def _pump_out(self, conn):
        while True:
            data = self.proc.stdout.read1(4096)
            if not data:
                break
            try:
                conn.sendall(data)
            except OSError:
                break

    def finish(self) -> str:
        self.thread.join(10)
        self.proc.wait(10)
        self.srv.close()
        return self.proc.stderr.read().decode()


def _open(dev, **kw):
    return can.Bus(interface="slcan", channel=f"socket://127.0.0.1:{dev.port}", sleep_after_open=0, **kw)


def test_python_can_slcan_opens_queries_and_round_trips_classic_and_fd_frames(slcan_host):
    dev = Device(slcan_host)
    bus = _open(dev, bitrate=500_000)  # C, S6, (no data rate), O
    try:
        assert bus.get_version(timeout=2) == (10, 13)
        assert bus.get_serial_number(timeout=2) == "PYFC"
        sent = [can.Message(arbitration_id=0x080, is_extended_id=False, data=b"\x2a"),
                can.Message(arbitration_id=0x101, is_extended_id=False, data=bytes(range(8))),
                can.Message(arbitration_id=0x7FF, is_extended_id=False, data=b""),
                can.Message(arbitration_id=0x201, is_extended_id=False, is_fd=True, bitrate_switch=True,
                            data=bytes(range(12))),
                can.Message(arbitration_id=0x281, is_extended_id=False, is_fd=True, bitrate_switch=True,
                            data=bytes(range(100, 164)))]
        for m in sent:
            bus.send(m)
        got = []
        while len(got) < len(sent):
            m = bus.recv(timeout=2)  # the "z" acknowledgements read as no frame
            if m is None:
                continue
            got.append(m)
        for a, b in zip(sent, got):
            assert (b.arbitration_id, bytes(b.data), b.is_fd, b.is_extended_id) == \
                   (a.arbitration_id, bytes(a.data), a.is_fd, a.is_extended_id)
            assert b.bitrate_switch == a.is_fd  # a frame is FD or not; FD ones go out with the switch
    finally:
        bus.shutdown()  # C
    assert dev.finish().strip() == "errors 0"


def test_bad_slcan_lines_get_the_bell_and_frames_wait_for_open(slcan_host):
    dev = Device(slcan_host)
    s = socket.create_connection(("127.0.0.1", dev.port))
    lines = [b"t12380102\r",  # before O: refused
             b"O\r", b"t1238010203040506070809\r",  # too long for DLC 8
             b"t12390102030405060708\r",  # classic DLC 9
             b"T1234567810\r", b"r1230\r",  # extended, remote: not the protocol's
             b"tG2310\r", b"t8001AA\r",  # bad hex, ID > 0x7FF
             b"d123C" + b"00" * 31 + b"\r",  # FD 24-byte code with 31 bytes
             b"Q\r", b"x" * 300 + b"\r",  # unknown command, overlong line
             b"t1230\r", b"C\r"]
    for ln in lines:
        s.sendall(ln)
    s.shutdown(socket.SHUT_WR)
    out = b""
    while True:
        d = s.recv(4096)
        if not d:
            break
        out += d
    s.close()
    err = dev.finish()
    assert out == b"\a" + b"\r" + b"\a" * 9 + b"z\r" + b"t1230\r" + b"\r#closed\n"
    assert err.strip() == "errors 10"


# ------------------------------------------------------------------ pyfc pil: the closed loop in QEMU

def _tolerance():
    """run.sh's tolerance of today's firmware test (newlib against glibc libm)."""
    import re
    text = (FW / "run.sh").read_text()
    return (float(re.search(r"ABS_TOL=\$\{ABS_TOL:-([0-9.e+-]+)\}", text).group(1)),
            float(re.search(r"REL_TOL=\$\{REL_TOL:-([0-9.e+-]+)\}", text).group(1)))


PIL_DURATION = 10.0
NEEDS_QEMU = pytest.mark.skipif(not (shutil.which("arm-none-eabi-gcc") and shutil.which("qemu-system-arm")),
                                reason="needs arm-none-eabi-gcc and qemu-system-arm")


@pytest.fixture(scope="module")
def float32_run(tmp_path_factory):
    """The same network in process, every agent on the float32 core: pyfc run --bus virtual --real float32."""
    import sys
    d = tmp_path_factory.mktemp("ref")
    p = subprocess.run([sys.executable, "-m", "pyfc.cli", "run", "example1", "--bus", "virtual", "--real", "float32",
                        "--duration", str(PIL_DURATION), "--json", "--out", d / "ref.npz"],
                       capture_output=True, text=True, cwd=d, timeout=300)
    assert p.returncode == 0, p.stderr
    return d / "ref.npz"


@NEEDS_QEMU
def test_pil_of_example1_for_10_s_matches_the_float32_in_process_run(netns_run, float32_run, tmp_path):
    """Agent 1 on the firmware (QEMU, slcan over its UART), agents 2 and 3 SIL processes, lockstep over
    udp_multicast inside a private network namespace; every agent's trajectory against the in-process
    float32 run, within run.sh's tolerance."""
    import json
    import sys

    import numpy as np

    out = netns_run([sys.executable, "-m", "pyfc.cli", "pil", "example1", "--agent", "1", "--duration",
                     str(PIL_DURATION), "--json", "--out", tmp_path / "pil.npz", "--build-dir", tmp_path / "fw",
                     "--wait", "20"], cwd=tmp_path, env={**os.environ, "PYFC_FIRMWARE_DIR": str(FW)}, timeout=900)
    assert out.returncode == 0, out.stderr[-3000:]
    m = json.loads(out.stdout)
    steps = int(round(PIL_DURATION / 0.01))
    assert "failure" not in m and m["steps"] == steps
    fw = m["firmware"]
    assert fw["agent"] == 1 and fw["steps"] == steps and fw["qemu_exit"] == 0 and fw["error"] is None
    ips = fw["instructions_per_step"]
    assert ips["n"] == steps and 1000 < ips["min"] <= ips["median"] <= ips["max"] < 20000
    assert 1000 < fw["stack_bytes"] < 128 * 1024
    assert 50 < fw["uart_bytes_per_tick"] < 400
    fits = fw["fits_period_at_hz"]
    assert fits["hz"] == 168e6 and fits["fits"] is True
    assert fits["worst_share"] == pytest.approx(ips["max"] / (168e6 * 0.01))
    assert fw["stepped_on_later_sync"] == 0 and fw["frames_refused"] == 0 and fw["port_errors"] == 0
    assert m["bus"]["frames"]["ticks_with_missing_states"] == 0
    abs_tol, rel_tol = _tolerance()
    with np.load(tmp_path / "pil.npz") as p, np.load(float32_run) as r:
        assert set(p.files) == set(r.files)  # the arrays of pyfc run --out
        for key in ("t", "yr", "t_u"):
            assert np.array_equal(p[key], r[key]), key
        for key in ("x", "u", "qu"):
            a, b = p[key], r[key]
            assert a.shape == b.shape, key
            bad = np.abs(a - b) > abs_tol + rel_tol * np.abs(b)
            assert not bad.any(), f"{key}: {bad.sum()} values beyond the tolerance, max |d| {np.abs(a - b).max():.3g}"
        # not trivially equal: the firmware's libm (newlib) is not the host's
        assert not np.array_equal(p["u"][:, 0], r["u"][:, 0])


def test_pil_refuses_bad_arguments_before_anything_runs(tmp_path):
    import sys
    for args, msg in ((["--agent", "4"], "--agent must be in 1..3"), (["--agent", "0"], "--agent must be in 1..3"),
                      (["--agent", "1", "--real", "float64"], "float32"),
                      (["--agent", "1", "--loss", "0.1"], "fault-free")):
        p = subprocess.run([sys.executable, "-m", "pyfc.cli", "pil", "example1", *args], capture_output=True,
                           text=True, cwd=tmp_path, timeout=60)
        assert p.returncode == 2 and msg in p.stderr, (args, p.stderr)
    p = subprocess.run([sys.executable, "-m", "pyfc.cli", "pil", "example1"], capture_output=True, text=True,
                       cwd=tmp_path, timeout=60)
    assert p.returncode == 2 and "--agent" in p.stderr
    # no firmware sources: one line, exit 2 (or the missing tools named first)
    p = subprocess.run([sys.executable, "-m", "pyfc.cli", "pil", "example1", "--agent", "1", "--firmware-dir",
                        str(tmp_path)], capture_output=True, text=True, cwd=tmp_path, timeout=60,
                       env={**os.environ, "PYFC_FIRMWARE_DIR": str(tmp_path)})
    assert p.returncode == 2 and ("pil_main.c" in p.stderr or "pyfc pil needs" in p.stderr), p.stderr


def test_pil_config_header_carries_the_float32_configuration_exactly():
    from pyfc import scenario
    from pyfc.can.node import LinkConfig
    from pyfc.can import pil

    sc = scenario.load("example1").deployed("float32")
    h = pil.config_header(sc, 1, LinkConfig(), 0.01)
    assert "#define PIL_AGENT 2" in h and "#define PIL_SLOTS 2" in h and "#define PIL_ORDER 2" in h
    assert "#define PIL_DT ((fc_real)0x1.47ae140000000p-7f)" in h  # float32(0.01), exact
    assert ".agent = {1, 3," in h  # agent 2's neighbours in slot order
    with pytest.raises(ValueError, match="not a float32"):
        pil._c_float(0.1)
    with pytest.raises(ValueError, match="NaN"):
        pil._c_float(float("nan"))


def test_an_agent_process_that_left_no_record_is_named_in_the_failure(tmp_path):
    import json

    from pyfc.can.sil import _record

    r = _record(str(tmp_path / "agent2.npz"), 1, 5, 2, killed=True)
    assert r["X"].shape == (6, 2) and json.loads(r["failure"]) == "agent 2 did not finish and was ended"
    assert json.loads(_record(str(tmp_path / "x.npz"), 0, 5, 2, killed=False)["failure"]) == "agent 1 left no record"
