"""Bus load of the protocol: frames/s, bits/s with worst-case bit stuffing, load %.

11-bit IDs. A classic data frame has 47 + 8 DLC bits on the wire (SOF,
arbitration, control, CRC, delimiters, ACK, EOF, intermission), of which
34 + 8 DLC are subject to stuffing; in the worst case a stuff bit follows every
four bits after the first: floor((34 + 8 DLC - 1) / 4). This is can-utils'
canbusload worst-case count.

A CAN FD frame (ISO 11898-1:2015, base format) has SOF, ID, RRS, IDE, FDF, res,
BRS (17 bits) and ESI, DLC (5) and the data, all dynamically stuffed (worst
case floor((22 + 8 len - 1) / 4)); then the CRC field, the stuff count (4 bits)
and CRC-17 (len <= 16) or CRC-21 with a fixed stuff bit before it and after
every 4 bits: 27 or 32 bits; then CRC delimiter, ACK, ACK delimiter, EOF and
intermission: 13 bits. With a bit-rate switch the part from ESI to the CRC
field runs at the data bit rate (the stuff bits counted there, but for the 4 of
the first 17 bits), the rest at the nominal one.
"""
from __future__ import annotations

import os

from . import codec as codec_mod


def frame_bits(dlc: int) -> int:
    """Worst-case bits of a classic frame."""
    return 47 + 8 * dlc + (34 + 8 * dlc - 1) // 4


def fd_frame_bits(length: int) -> tuple[int, int]:
    """Worst-case (nominal-rate, data-rate) bits of a CAN FD frame of `length` data bytes."""
    stuff = (22 + 8 * length - 1) // 4
    arbitration_stuff = (17 - 1) // 4
    crc_field = 27 if length <= 16 else 32
    nominal = 17 + arbitration_stuff + 13
    data = 5 + 8 * length + (stuff - arbitration_stuff) + crc_field
    return nominal, data


def per_tick(n_agents: int, order: int, pinned: bool = True, cdc=None) -> list[tuple[int, bool]]:
    """(length, fd) of the frames of one tick: SYNC, reference, and every agent's states."""
    cdc = codec_mod.Codec(order) if cdc is None else cdc
    frames = [cdc.wire("sync")]  # authenticated: every frame secured, CAN FD
    if pinned:
        frames += [cdc.wire("reference")] * cdc.reference_parts
    frames += [cdc.wire("state")] * (n_agents * cdc.state_parts)
    return frames


def _wire(frames) -> tuple[int, int, int, bool]:
    """(frames, nominal-rate bits, data-rate bits, any FD) of (length, fd, count) triples."""
    n = nominal = data = 0
    fd_any = False
    for length, fd, count in frames:
        n += count
        if fd:
            a, b = fd_frame_bits(length)
            nominal, data, fd_any = nominal + a * count, data + b * count, True
        else:
            nominal += frame_bits(length) * count
    return n, nominal, data, fd_any


def _report(n: int, nominal: int, data: int, fd: bool, seconds: float, bitrate: float,
            data_bitrate: float | None) -> dict:
    data_rate = bitrate if data_bitrate is None else data_bitrate
    rate = 1.0 / seconds
    share = nominal * rate / bitrate + data * rate / data_rate  # of the wire's time
    rep = {"frames_per_s": n * rate, "bits_per_s": (nominal + data) * rate, "bitrate": bitrate,
           "load_percent": 100.0 * share, "fits": share <= 1.0}
    if fd:
        rep["fd"] = True
        rep["data_bitrate"] = data_rate
    return rep


def load(n_agents: int, order: int, dt: float, bitrate: float = 1_000_000, frames_per_tick=None, cdc=None,
         data_bitrate: float | None = None) -> dict:
    """The bus model's figures for one tick's frames every dt; load_percent is the wire time's share."""
    frames = per_tick(n_agents, order, cdc=cdc) if frames_per_tick is None else [
        f if isinstance(f, tuple) else (f, False) for f in frames_per_tick]
    return _report(*_wire((length, fd, 1) for length, fd in frames), dt, bitrate, data_bitrate)


class Tally:
    """The frames seen on a bus, by (length, fd): the measured load over a stretch of wall time."""

    def __init__(self):
        self.counts: dict[tuple[int, bool], int] = {}

    def add(self, msg) -> None:
        key = (len(msg.data), bool(msg.is_fd))
        self.counts[key] = self.counts.get(key, 0) + 1

    @property
    def frames(self) -> int:
        return sum(self.counts.values())

    def load(self, seconds: float, bitrate: float = 1_000_000, data_bitrate: float | None = None) -> dict:
        """The same figures as load(), from the frames counted over `seconds` (> 0)."""
        if not seconds > 0:
            raise ValueError(f"seconds must be > 0, got {seconds}")
        rep = _report(*_wire((length, fd, c) for (length, fd), c in sorted(self.counts.items())), seconds,
                      bitrate, data_bitrate)
        return {"frames": self.frames, "seconds": seconds, **rep}


class InterfaceCounters:
    """A SocketCAN interface's own frame counters (/sys/class/net/IF/statistics) from now on:
    they count the frames that acceptance filters keep out of every process too."""

    def __init__(self, channel: str, root: str = "/sys/class/net"):
        self.path = f"{root}/{channel}"
        self.start = self._read()

    def _read(self) -> dict | None:
        try:
            return {k: int(open(f"{self.path}/statistics/{k}").read()) for k in ("tx_packets", "rx_packets")}
        except (OSError, ValueError):
            return None

    def delta(self) -> dict | None:
        """{"tx_packets", "rx_packets", "frames_on_bus"} since construction, or None where the counters
        cannot be read. On a virtual interface (vcan) every frame of every socket passes its tx once and
        its rx counts the same frames again (the loopback); a controller counts its own frames in tx and
        the other nodes' in rx."""
        now = self._read()
        if now is None or self.start is None:
            return None
        d = {k: now[k] - self.start[k] for k in now}
        virtual = "/devices/virtual/" in os.path.realpath(self.path)  # sysfs: vcan has no device
        d["frames_on_bus"] = d["tx_packets"] if virtual else d["tx_packets"] + d["rx_packets"]
        return d
