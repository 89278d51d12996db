"""One seam for every transport: a python-can Bus from a short spec.

    virtual[:CHANNEL]              in-process (python-can's virtual bus)
    socketcan:IF                   SocketCAN, e.g. socketcan:vcan0
    udp_multicast[:GROUP][@PORT]   UDP multicast (several processes or hosts)
    INTERFACE[:CHANNEL]            any other interface python-can knows: pcan:PCAN_USBBUS1,
                                   kvaser:0, vector:0, slcan:/dev/ttyACM0, slcan:socket://HOST:PORT,
                                   socketcand:..., gs_usb:..., with the rest of its settings from
                                   python-can's configuration (can.rc, $CAN_BITRATE, ...)
    config                         python-can's own configuration alone (can.rc: ~/.canrc, ./can.ini,
                                   or $CAN_INTERFACE and $CAN_CHANNEL): `pyfc sil` without --bus
"""
from __future__ import annotations

import re

import can

DEFAULT_UDP_PORT = 43113
CONFIG = "config"
GRAMMAR = ("virtual[:CHANNEL], socketcan:IF, udp_multicast[:GROUP][@PORT], INTERFACE[:CHANNEL] for any "
           "interface python-can knows, or config (python-can's can.rc / environment)")


def interfaces() -> list[str]:
    """The interface names python-can knows (its own and its plugins')."""
    return sorted(can.interfaces.VALID_INTERFACES)


def parse(spec: str | None) -> tuple[str, dict]:
    """(interface, can.Bus keyword arguments) of a --bus spec; ValueError naming the spec otherwise."""
    if spec is None or spec == CONFIG:
        return CONFIG, {}
    m = re.fullmatch(r"([A-Za-z][A-Za-z0-9_]*)(?:([:@])(.*))?", spec, re.S)
    if not m:
        raise ValueError(f"--bus must be {GRAMMAR}, got {spec!r}")
    kind, sep, rest = m.group(1), m.group(2), m.group(3) or ""
    if kind == "udp_multicast":
        from can.interfaces.udp_multicast import UdpMulticastBus

        # the group may be IPv6 (colons): the port is what follows the last '@'
        text = rest if sep == ":" else ("@" + rest if sep == "@" else "")
        group, _, port = text.rpartition("@") if "@" in text else (text, "", "")
        try:
            port_n = int(port) if port else DEFAULT_UDP_PORT
        except ValueError:
            raise ValueError(f"--bus {spec!r}: the udp_multicast port must be an integer, got {port!r}") from None
        if not 0 < port_n < 65536:
            raise ValueError(f"--bus {spec!r}: the udp_multicast port must be in 1..65535, got {port_n}")
        return "udp_multicast", {"channel": group or UdpMulticastBus.DEFAULT_GROUP_IPv6, "port": port_n}
    if sep == "@":
        raise ValueError(f"--bus {spec!r}: only udp_multicast takes @PORT; the forms are {GRAMMAR}")
    if kind == "virtual":
        return "virtual", {"channel": rest or "pyfc"}
    if kind == "socketcan" and not rest:
        raise ValueError("socketcan needs an interface: --bus socketcan:vcan0")
    if kind not in can.interfaces.VALID_INTERFACES:
        close = [i for i in interfaces() if i.startswith(kind[:3].lower())]
        hint = f" (did you mean {', '.join(close)}?)" if close else ""
        raise ValueError(f"--bus {spec!r}: {kind!r} is not an interface python-can knows{hint}; it knows "
                         f"{', '.join(interfaces())}")
    return kind, ({"channel": rest} if rest else {})


# the protocol's IDs (fc_can.h): SYNC 0x080, the reference 0x0F0-0x0F1, the states 0x100-0x1FF
PROTOCOL_FILTERS = [{"can_id": 0x080, "can_mask": 0x7FF, "extended": False},
                    {"can_id": 0x0F0, "can_mask": 0x7FE, "extended": False},
                    {"can_id": 0x100, "can_mask": 0x700, "extended": False}]


def _configured() -> bool:
    """python-can's configuration (can.rc, environment) names an interface."""
    try:
        return bool(can.util.load_config().get("interface"))
    except can.CanInterfaceNotImplementedError:  # none given, or one it does not know
        return False


def open_bus(spec: str | None, fd: bool = False, protocol_only: bool = False) -> can.BusABC:
    """fd: CAN FD frames too (socketcan: fd=True, the interface needs MTU 72; udp_multicast carries
    them always; the virtual bus is told its protocol; any other interface gets fd=True, which
    python-can's FD-capable interfaces take). protocol_only: on SocketCAN, the kernel's acceptance
    filter passes only the protocol's IDs, as a CAN controller's filter would, so that another
    node's traffic costs the process nothing (and is not counted); elsewhere every frame is read
    and the frames outside the protocol are counted as FC_E_CAN_ID."""
    interface, kwargs = parse(spec)
    if interface == "socketcan" and protocol_only:
        kwargs["can_filters"] = PROTOCOL_FILTERS
    if interface == "virtual":
        kwargs["protocol"] = can.CanProtocol.CAN_FD if fd else can.CanProtocol.CAN_20
    elif interface != "udp_multicast" and fd:
        kwargs["fd"] = True
    where = "python-can's configuration" if interface == CONFIG else repr(spec)
    if interface == CONFIG and not _configured():
        raise ValueError("no --bus given and python-can has no configuration: give --bus INTERFACE:CHANNEL, or "
                         "configure python-can (~/.canrc or ./can.ini with [default] interface = ..., or "
                         "$CAN_INTERFACE and $CAN_CHANNEL)")
    try:
        if interface == CONFIG:
            return can.Bus(**kwargs)
        return can.Bus(interface=interface, **kwargs)
    except AssertionError:  # a failed check, not a driver's refusal
        raise
    except can.CanInterfaceNotImplementedError as exc:  # a driver or a library missing
        raise ValueError(f"cannot open {where}: its driver is not available here: {exc}") from None
    except Exception as exc:  # noqa: BLE001 - third-party drivers raise anything (kvaser without canlib: NameError)
        raise ValueError(f"cannot open {where}: {type(exc).__name__}: {exc}") from None
