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


def load(n_agents: int, order: int, dt: float, bitrate: float = 1_000_000, frames_per_tick=None, cdc=None,
         data_bitrate: float | None = None) -> dict:
    """The bus model's figures for one tick's frames every dt; load_percent is the wire time's share."""
    frames = per_tick(n_agents, order, cdc=cdc) if frames_per_tick is None else [
        f if isinstance(f, tuple) else (f, False) for f in frames_per_tick]
    data_rate = bitrate if data_bitrate is None else data_bitrate
    rate = 1.0 / dt
    nominal = data = 0  # bits per tick at the nominal and at the data bit rate
    for length, fd in frames:
        if fd:
            a, b = fd_frame_bits(length)
            nominal, data = nominal + a, data + b
        else:
            nominal += frame_bits(length)
    share = nominal * rate / bitrate + data * rate / data_rate  # of the wire's time
    rep = {"frames_per_s": len(frames) * rate, "bits_per_s": (nominal + data) * rate, "bitrate": bitrate,
           "load_percent": 100.0 * share, "fits": share <= 1.0}
    if any(fd for _, fd in frames):
        rep["fd"] = True
        rep["data_bitrate"] = data_rate
    return rep
