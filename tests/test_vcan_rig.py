"""The virtual CAN rig itself: python-can and can-utils on vcan0.

Outside a CAN-capable kernel these skip; .ci/run runs them in hil/vcan-vm.
"""
import importlib
import os
import re
import shutil
import subprocess
import time

import pytest

pytestmark = pytest.mark.vcan


@pytest.fixture(scope="session")
def pycan(vcan0):
    """The python-can module (skipped without it, an error under PYFC_REQUIRE_VCAN=1)."""
    try:
        return importlib.import_module("can")
    except ImportError:
        msg = "python-can not installed (pip install python-can)"
        if os.environ.get("PYFC_REQUIRE_VCAN") == "1":
            pytest.fail(f"PYFC_REQUIRE_VCAN=1 but {msg}", pytrace=False)
        pytest.skip(msg)


@pytest.fixture(scope="session")
def can_utils(vcan0):
    missing = [t for t in ("cansend", "candump") if shutil.which(t) is None]
    if missing:
        pytest.skip(f"{'/'.join(missing)} not found (apt-get install can-utils)")


def open_bus(pycan, channel, **kw):
    return pycan.Bus(interface="socketcan", channel=channel, **kw)


@pytest.mark.parametrize(
    "can_id, extended, fd, data",
    [
        (0x123, False, False, bytes(range(8))),
        (0x1ABCDE0F, True, False, b"\x00\xff"),
        (0x7FF, False, False, b""),
        (0x456, False, True, bytes(range(0x40, 0x50))),  # CAN FD, 16 bytes
    ],
    ids=["std", "ext", "empty", "fd16"],
)
def test_python_can_frame_round_trip(vcan0, pycan, can_id, extended, fd, data):
    with open_bus(pycan, vcan0, fd=fd) as tx, open_bus(pycan, vcan0, fd=fd) as rx:
        tx.send(pycan.Message(arbitration_id=can_id, is_extended_id=extended, is_fd=fd, data=data))
        got = rx.recv(timeout=5.0)
    assert got is not None, "the second Bus received nothing"
    assert (got.arbitration_id, got.is_extended_id, got.is_fd) == (can_id, extended, fd)
    assert bytes(got.data) == data


def test_cansend_frame_reaches_python_can(vcan0, pycan, can_utils):
    with open_bus(pycan, vcan0) as rx:
        subprocess.run(["cansend", vcan0, "123#DEADBEEF"], check=True, timeout=30)
        got = rx.recv(timeout=5.0)
    assert got is not None, "python-can received nothing from cansend"
    assert (got.arbitration_id, got.is_extended_id) == (0x123, False)
    assert bytes(got.data) == bytes.fromhex("DEADBEEF")


def test_candump_shows_python_can_frame(vcan0, pycan, can_utils):
    dump = subprocess.Popen(
        ["candump", "-L", "-n", "1", vcan0],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )
    try:
        time.sleep(0.3)  # let candump bind its socket ...
        msg = pycan.Message(arbitration_id=0x321, is_extended_id=False, data=bytes.fromhex("CAFE0042"))
        with open_bus(pycan, vcan0) as tx:
            deadline = time.monotonic() + 20
            while dump.poll() is None and time.monotonic() < deadline:
                tx.send(msg)  # ... and resend until it has seen one (slow under TCG)
                try:
                    dump.wait(timeout=0.2)
                except subprocess.TimeoutExpired:
                    pass
        out, err = dump.communicate(timeout=5)
    finally:
        if dump.poll() is None:
            dump.kill()
            dump.wait()
    assert dump.returncode == 0, f"candump failed: {err.strip()}"
    # candump -L log format: "(seconds.micros) IF ID#DATA"
    assert re.fullmatch(rf"\(\d+\.\d{{6}}\) {vcan0} 321#CAFE0042", out.strip()), out
