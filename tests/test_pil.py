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
