"""One seam for every transport: a python-can Bus from a short spec.

    virtual[:CHANNEL]            in-process (python-can's virtual bus)
    socketcan:IF                 SocketCAN, e.g. socketcan:vcan0
    udp_multicast[:GROUP][@PORT] UDP multicast (several processes or hosts)
"""
from __future__ import annotations

import can

DEFAULT_UDP_PORT = 43113


def parse(spec: str) -> tuple[str, dict]:
    kind, _, rest = spec.partition(":")
    if kind == "virtual":
        return "virtual", {"channel": rest or "pyfc"}
    if kind == "socketcan":
        if not rest:
            raise ValueError("socketcan needs an interface: --bus socketcan:vcan0")
        return "socketcan", {"channel": rest}
    if kind == "udp_multicast":
        from can.interfaces.udp_multicast import UdpMulticastBus

        group, _, port = rest.partition("@")
        try:
            port_n = int(port) if port else DEFAULT_UDP_PORT
        except ValueError:
            raise ValueError(f"udp_multicast port must be an integer, got {port!r}") from None
        return "udp_multicast", {"channel": group or UdpMulticastBus.DEFAULT_GROUP_IPv6, "port": port_n}
    raise ValueError(f"--bus must be virtual[:CHANNEL], socketcan:IF or udp_multicast[:GROUP][@PORT], got {spec!r}")


# the protocol's IDs (fc_can.h): SYNC 0x080, the reference 0x0F0-0x0F1, the states 0x100-0x1FF
PROTOCOL_FILTERS = [{"can_id": 0x080, "can_mask": 0x7FF, "extended": False},
                    {"can_id": 0x0F0, "can_mask": 0x7FE, "extended": False},
                    {"can_id": 0x100, "can_mask": 0x700, "extended": False}]


def open_bus(spec: str, fd: bool = False, protocol_only: bool = False) -> can.BusABC:
    """fd: CAN FD frames too (socketcan: fd=True, the interface needs MTU 72; udp_multicast carries
    them always; the virtual bus is told its protocol). protocol_only: on SocketCAN, the kernel's
    acceptance filter passes only the protocol's IDs, as a CAN controller's filter would, so that
    another node's traffic costs the process nothing (and is not counted); elsewhere every frame
    is read and the frames outside the protocol are counted as FC_E_CAN_ID."""
    interface, kwargs = parse(spec)
    if interface == "socketcan" and protocol_only:
        kwargs["can_filters"] = PROTOCOL_FILTERS
    if interface == "socketcan" and fd:
        kwargs["fd"] = True
    elif interface == "virtual":
        kwargs["protocol"] = can.CanProtocol.CAN_FD if fd else can.CanProtocol.CAN_20
    try:
        return can.Bus(interface=interface, **kwargs)
    except (OSError, can.CanError, ImportError) as exc:
        raise ValueError(f"cannot open {spec}: {exc}") from None
