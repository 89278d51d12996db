"""pytest helpers for the SocketCAN tests (marker ``vcan``, fixture ``vcan0``).

This machine's kernel may have no CAN at all; .ci/run then runs these tests
inside hil/vcan-vm with PYFC_REQUIRE_VCAN=1, where a missing vcan0 is an
error instead of a skip (so the VM run can never pass by skipping).
"""
import os
import socket

import pytest

VCAN_SKIP_REASON = "no vcan0 here (kernel without CAN): .ci/run runs these tests inside hil/vcan-vm"


def pytest_configure(config):
    config.addinivalue_line(
        "markers", "vcan: needs the SocketCAN interface vcan0 (hil/vcan-vm provides one)"
    )


def _why_no_can(ifname):
    """None if a raw CAN socket can be bound to ifname, else the reason."""
    try:
        sock = socket.socket(socket.AF_CAN, socket.SOCK_RAW, socket.CAN_RAW)
    except (AttributeError, OSError) as exc:  # AttributeError: Python built without AF_CAN
        return f"cannot open a CAN_RAW socket: {exc}"
    try:
        sock.bind((ifname,))
    except OSError as exc:
        return f"cannot bind a CAN_RAW socket to {ifname}: {exc}"
    finally:
        sock.close()
    return None


@pytest.fixture(scope="session")
def vcan0():
    """The name of a usable SocketCAN interface, "vcan0"; skips (or fails) without one."""
    why = _why_no_can("vcan0")
    if why is not None:
        if os.environ.get("PYFC_REQUIRE_VCAN") == "1":
            pytest.fail(f"PYFC_REQUIRE_VCAN=1 but vcan0 is unusable: {why}", pytrace=False)
        pytest.skip(VCAN_SKIP_REASON)
    yield "vcan0"
