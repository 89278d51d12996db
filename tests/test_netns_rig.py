"""The private network namespace rig (hil/netns-run) and the guard that keeps udp_multicast
off the host's interfaces (tests/conftest.py)."""
import json
import os
import socket
import subprocess
import sys

import pytest

from netns import HOST_UDP_REFUSED, NETNS_RUN, in_private_netns
from pyfc.can.transport import open_bus

# run inside the namespace: who is there, and a frame over each default group
PROBE = r"""
import json, subprocess
import can
from can.interfaces.udp_multicast import UdpMulticastBus as U
from netns import in_private_netns
links = subprocess.run(["ip", "-j", "link", "show"], capture_output=True, text=True, check=True).stdout
routes = [subprocess.run(["ip", f, "-j", "route", "show", "default"], capture_output=True, text=True,
                         check=True).stdout for f in ("-4", "-6")]
got = {}
for group in (U.DEFAULT_GROUP_IPv6, U.DEFAULT_GROUP_IPv4):
    with can.Bus(interface="udp_multicast", channel=group, port=43117) as tx, \
         can.Bus(interface="udp_multicast", channel=group, port=43117) as rx:
        tx.send(can.Message(arbitration_id=0x123, data=b"netns", is_extended_id=False))
        m = rx.recv(timeout=5)
        got[group] = None if m is None else [m.arbitration_id, bytes(m.data).decode()]
print(json.dumps({"links": sorted(l["ifname"] for l in json.loads(links)),
                  "default_routes": [json.loads(r) for r in routes], "frames": got,
                  "in_private_netns": in_private_netns()}))
"""


def test_udp_multicast_is_refused_in_the_host_namespace(monkeypatch):
    if in_private_netns():
        pytest.skip("this pytest runs inside a private namespace: udp_multicast is allowed here")

    def no_socket(*args, **kwargs):  # a second fence: a broken guard must not reach the network
        raise AssertionError("a socket was opened before the guard refused")

    monkeypatch.setattr(socket, "socket", no_socket)
    with pytest.raises(ValueError) as exc:  # the guard's RuntimeError, as pyfc reports a bus it cannot open
        open_bus("udp_multicast")
    assert str(exc.value) == f"cannot open 'udp_multicast': RuntimeError: {HOST_UDP_REFUSED}"


def test_the_namespace_holds_only_its_veth_pair_and_multicast_works_there(netns_run, tmp_path):
    env = dict(os.environ, PYTHONPATH=str(NETNS_RUN.parents[1] / "tests"),
               PATH=os.environ.get("PATH", "") + ":/usr/sbin:/sbin")
    out = netns_run([sys.executable, "-c", PROBE], cwd=tmp_path, env=env)
    assert out.returncode == 0, out.stderr
    r = json.loads(out.stdout)
    assert r["links"] == ["lo", "v0", "v1"]
    assert r["default_routes"] == [[], []]  # nowhere to go but the namespace's own links
    assert r["in_private_netns"]
    assert all(f == [0x123, "netns"] for f in r["frames"].values()), r["frames"]


def test_netns_run_returns_the_status_and_removes_the_namespace(netns_run, tmp_path):
    out = netns_run(["bash", "-c", 'echo "$PYFC_NETNS"; exit 7'])
    assert out.returncode == 7
    name = out.stdout.strip()
    assert name.startswith("pyfc-test-")
    listed = subprocess.run(["ip", "netns", "list"], capture_output=True, text=True, check=True).stdout
    assert name not in listed.split()


def test_netns_run_never_touches_an_existing_namespace(netns_run):
    # inside NAME, ask for NAME again: refused with the rig's status, and NAME is still there
    out = netns_run(["bash", "-c", f'echo "$PYFC_NETNS"; {NETNS_RUN} "$PYFC_NETNS" -- true; echo "$?"; '
                                   'ip netns list | cut -d" " -f1'])
    assert out.returncode == 0, out.stderr
    name, status, *listed = out.stdout.split()
    assert status == "125" and f"network namespace {name} exists already" in out.stderr
    assert name in listed
