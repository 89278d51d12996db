"""--bus INTERFACE:CHANNEL for any interface python-can knows, and python-can's own configuration
without --bus. The SIL runs over python-can's slcan interface (`slcan:socket://HOST:PORT`, the
Lawicel ASCII protocol over TCP) to a small fake device in this test: a hub on 127.0.0.1 that
answers slcan's commands and relays every frame line to the other open connections, as a bus
would. Classic and CAN FD frames ('t' and 'd'/'b' lines) are both bit-identical to the virtual bus.
"""
import socket
import threading

import numpy as np
import pytest

from pyfc import scenario
from pyfc.can.faults import Faults
from pyfc.can.inprocess import run_virtual
from pyfc.can.node import LinkConfig
from pyfc.can.sil import run_sil
from pyfc.can.transport import parse
from pyfc.cli import main

pytest.importorskip("serial", reason="python-can's slcan needs pyserial (the test extra has it)")

FRAME_LINES = b"tTdDbBrR"


class SlcanHub:
    """A fake slcan device shared by every connection: commands get slcan's OK (CR); a frame line
    from one connection goes to every other one that has not closed its channel ("C"). Loopback
    only."""

    def __init__(self):
        self.server = socket.create_server(("127.0.0.1", 0))
        self.port = self.server.getsockname()[1]
        self.open: dict[socket.socket, threading.Lock] = {}
        self.lock = threading.Lock()
        self.frames = 0
        self.commands: list[bytes] = []
        self.stop = False
        threading.Thread(target=self._accept, daemon=True).start()

    def _accept(self):
        while not self.stop:
            try:
                conn, _ = self.server.accept()
            except OSError:
                return
            conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            wlock = threading.Lock()
            with self.lock:  # on the bus from the connection on: python-can's "O" is not waited for,
                self.open[conn] = wlock  # so a frame sent just after it must not be lost
            threading.Thread(target=self._serve, args=(conn, wlock), daemon=True).start()

    def _send(self, conn, data: bytes):
        lock = self.open.get(conn)
        if lock is None:
            return
        with lock:
            try:
                conn.sendall(data)
            except OSError:
                pass

    def _serve(self, conn, wlock):
        buf = b""
        try:
            while True:
                chunk = conn.recv(65536)
                if not chunk:
                    return
                buf += chunk
                while b"\r" in buf:
                    line, buf = buf.split(b"\r", 1)
                    if line[:1] and line[:1] in FRAME_LINES:
                        with self.lock:
                            self.frames += 1
                            others = [c for c in self.open if c is not conn]
                        for c in others:
                            self._send(c, line + b"\r")
                        continue
                    with self.lock:
                        self.commands.append(line[:1])
                        if line[:1] in (b"O", b"L"):
                            self.open[conn] = wlock
                        elif line[:1] == b"C":
                            self.open.pop(conn, None)
                    with wlock:
                        conn.sendall(b"\r")
        except OSError:
            return
        finally:
            with self.lock:
                self.open.pop(conn, None)
            conn.close()

    def close(self):
        self.stop = True
        self.server.close()


@pytest.fixture
def hub():
    h = SlcanHub()
    yield h
    h.close()


def assert_identical(a, b):
    for key in ("x", "u", "qu"):
        assert np.array_equal(getattr(a, key), getattr(b, key)), key


@pytest.mark.parametrize("name, ticks", [("example1", 30), ("example2", 20)])  # classic; CAN FD
def test_sil_over_slcan_to_a_fake_device_is_bit_identical(hub, name, ticks):
    sc = scenario.load(name)
    result, stats = run_sil(name, f"slcan:socket://127.0.0.1:{hub.port}", None, ticks * sc.dt, None, LinkConfig(),
                            Faults(), wait=20.0)
    assert result.failure is None and stats["ticks_with_missing_states"] == 0
    assert_identical(result, run_virtual(sc, ticks, sc.dt, LinkConfig(), Faults())[0])
    assert hub.frames >= ticks * (2 + sc.n_agents) and b"O" in hub.commands
    assert "interface" not in stats["measured"]  # the interface counters are SocketCAN's


def test_without_bus_the_sil_takes_python_cans_configuration(hub, monkeypatch):
    """No --bus: python-can's configuration, here its environment ($CAN_INTERFACE, $CAN_CHANNEL),
    which the agent processes inherit."""
    monkeypatch.setenv("CAN_INTERFACE", "slcan")
    monkeypatch.setenv("CAN_CHANNEL", f"socket://127.0.0.1:{hub.port}")
    sc = scenario.load("example1")
    result, stats = run_sil("example1", None, None, 20 * sc.dt, None, LinkConfig(), Faults(), wait=20.0)
    assert result.failure is None
    assert_identical(result, run_virtual(sc, 20, sc.dt, LinkConfig(), Faults())[0])


def test_cli_sil_over_slcan_prints_the_run(hub, capsys):
    rc = main(["sil", "example1", "--bus", f"slcan:socket://127.0.0.1:{hub.port}", "--duration", "0.1", "--json"])
    assert rc == 0, capsys.readouterr().err
    assert '"bounded": true' in capsys.readouterr().out


@pytest.mark.parametrize("spec, words", [
    ("pcn:PCAN_USBBUS1", ["'pcn' is not an interface python-can knows", "pcan"]),
    ("udp_multicast@x", ["port must be an integer"]),
    ("udp_multicast@70000", ["port must be in 1..65535"]),
    ("virtual@3", ["only udp_multicast takes @PORT"]),
    ("3com", ["--bus must be"]),
])
def test_a_bad_bus_is_one_line_naming_it(capsys, spec, words):
    assert main(["sil", "example1", "--bus", spec, "--duration", "0.1"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and all(w in err for w in words), err


def test_a_missing_driver_or_configuration_is_one_line(capsys, monkeypatch, tmp_path):
    # an interface whose library is not installed here (PCAN-Basic)
    assert main(["sil", "example1", "--bus", "pcan:PCAN_USBBUS1", "--duration", "0.1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith("pyfc: error: cannot open 'pcan:PCAN_USBBUS1'"), err
    # no --bus and no python-can configuration at all
    for var in ("CAN_INTERFACE", "CAN_CHANNEL", "CAN_CONFIG", "CAN_BITRATE"):
        monkeypatch.delenv(var, raising=False)
    monkeypatch.setenv("HOME", str(tmp_path))
    monkeypatch.chdir(tmp_path)
    assert main(["sil", "example1", "--duration", "0.1"]) == 2
    err = capsys.readouterr().err.strip()
    assert "python-can has no configuration" in err and "--bus INTERFACE:CHANNEL" in err


def test_the_documented_forms_parse():
    assert parse("udp_multicast@41001")[1]["port"] == 41001  # the help's udp_multicast[:GROUP][@PORT]
    assert parse("udp_multicast:ff15::1@5000")[1] == {"channel": "ff15::1", "port": 5000}
    assert parse("udp_multicast:239.0.0.1") == ("udp_multicast", {"channel": "239.0.0.1", "port": 43113})
    assert parse("slcan:socket://127.0.0.1:5000") == ("slcan", {"channel": "socket://127.0.0.1:5000"})
    assert parse("kvaser:0") == ("kvaser", {"channel": "0"})
    assert parse("socketcand") == ("socketcand", {})
    assert parse(None) == parse("config") == ("config", {})
