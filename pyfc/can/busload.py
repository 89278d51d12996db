"""Bus load of the protocol: frames/s, bits/s with worst-case bit stuffing, load %.

Classic CAN, 11-bit IDs. A data frame has 47 + 8 DLC bits on the wire
(SOF, arbitration, control, CRC, delimiters, ACK, EOF, intermission), of
which 34 + 8 DLC are subject to stuffing; in the worst case a stuff bit
follows every four bits after the first: floor((34 + 8 DLC - 1) / 4). This
is can-utils' canbusload worst-case count.
"""
from __future__ import annotations

from . import codec


def frame_bits(dlc: int) -> int:
    return 47 + 8 * dlc + (34 + 8 * dlc - 1) // 4


def per_tick(n_agents: int, order: int, pinned: bool = True) -> list[int]:
    """DLCs of the frames of one tick: SYNC, reference, and every agent's states."""
    dlcs = [1]
    if pinned:
        dlcs += [8] * codec.parts(order + 1)
    dlcs += [8] * (n_agents * codec.parts(order))
    return dlcs


def load(n_agents: int, order: int, dt: float, bitrate: float = 1_000_000, frames_per_tick: list[int] | None = None) -> dict:
    dlcs = per_tick(n_agents, order) if frames_per_tick is None else frames_per_tick
    rate = 1.0 / dt
    bits = sum(frame_bits(d) for d in dlcs) * rate
    return {"frames_per_s": len(dlcs) * rate, "bits_per_s": bits, "bitrate": bitrate,
            "load_percent": 100.0 * bits / bitrate, "fits": bits <= bitrate}
