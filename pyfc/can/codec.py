"""The protocol's frames, packed and checked by the C core (fc_can)."""
from __future__ import annotations

import dataclasses

import can
import numpy as np

from .._core import ffi, lib
from .._status import check, message, name

SYNC_ID = lib.FC_CAN_ID_SYNC
REFERENCE_ID = lib.FC_CAN_ID_REFERENCE
STATE_ID = lib.FC_CAN_ID_STATE
PART_STRIDE = lib.FC_CAN_STATE_PART_STRIDE
VALUES_PER_FRAME = lib.FC_CAN_VALUES_PER_FRAME
MAX_AGENT = lib.FC_CAN_MAX_AGENT
KIND = {lib.FC_CAN_KIND_SYNC: "sync", lib.FC_CAN_KIND_REFERENCE: "reference", lib.FC_CAN_KIND_STATE: "state"}
DEFAULT_LSB = 2.0**-12  # +-8 in int16; a power of two, so decoded values are exact in double


class FrameError(ValueError):
    """A received frame failed its checks; .reason is the C status name."""

    def __init__(self, status: int):
        super().__init__(f"{message(status)} [{name(status)}]")
        self.reason = name(status)


@dataclasses.dataclass
class Decoded:
    kind: str  # "sync" | "reference" | "state"
    agent: int
    part: int
    counter: int
    values: tuple


def parts(n_values: int) -> int:
    return lib.fc_can_parts(n_values)


class Codec:
    def __init__(self, state_lsb: float = DEFAULT_LSB, reference_lsb: float = DEFAULT_LSB):
        self._c = ffi.new("fc_can_codec *")
        check(lib.fc_can_codec_init(self._c, float(state_lsb), float(reference_lsb)), "CAN codec")
        self.state_lsb, self.reference_lsb = float(state_lsb), float(reference_lsb)
        self._f = ffi.new("fc_can_frame *")
        self._m = ffi.new("fc_can_message *")
        self._v = ffi.new("fc_real[3]")

    def _message(self) -> can.Message:
        f = self._f
        return can.Message(arbitration_id=f.id, is_extended_id=False, dlc=f.dlc,
                           data=bytes(ffi.buffer(f.data, f.dlc)))

    def sync(self, counter: int) -> can.Message:
        check(lib.fc_can_pack_sync(counter & 0xFF, self._f), "SYNC frame")
        return self._message()

    def _values(self, values) -> int:
        vals = np.asarray(values, dtype=np.float64).ravel()
        for k, v in enumerate(vals):
            self._v[k] = v
        return vals.size

    @staticmethod
    def _checked(values, what: str) -> np.ndarray:
        vals = np.asarray(values, dtype=np.float64).ravel()
        if parts(vals.size) == 0:
            raise ValueError(f"{what}: 1..{VALUES_PER_FRAME * lib.FC_CAN_MAX_PARTS} values, got {vals.size}")
        return vals

    def reference(self, values, counter: int) -> list[can.Message]:
        """Every reference frame of y_r..y_r^(n) (n + 1 values)."""
        vals = self._checked(values, "reference frame")
        out = []
        for part in range(parts(vals.size)):
            chunk = vals[VALUES_PER_FRAME * part: VALUES_PER_FRAME * (part + 1)]
            n = self._values(chunk)
            check(lib.fc_can_pack_reference(self._c, part, self._v, n, counter & 0xFF, self._f), "reference frame")
            out.append(self._message())
        return out

    def state(self, agent: int, values, counter: int) -> list[can.Message]:
        """Every state frame of one agent's x_1..x_n."""
        vals = self._checked(values, f"state frame of agent {agent}")
        out = []
        for part in range(parts(vals.size)):
            chunk = vals[VALUES_PER_FRAME * part: VALUES_PER_FRAME * (part + 1)]
            n = self._values(chunk)
            check(lib.fc_can_pack_state(self._c, agent, part, self._v, n, counter & 0xFF, self._f),
                  f"state frame of agent {agent}")
            out.append(self._message())
        return out

    def decode(self, msg: can.Message) -> Decoded:
        """Checks and decodes; raises FrameError (ID, DLC, CRC) otherwise."""
        if msg.is_extended_id or msg.is_remote_frame or msg.is_error_frame or msg.dlc > 8:
            raise FrameError(lib.FC_E_CAN_ID)
        f = self._f
        f.id, f.dlc = msg.arbitration_id, msg.dlc
        data = bytes(msg.data[: msg.dlc]).ljust(8, b"\0")
        ffi.memmove(f.data, data, 8)
        st = lib.fc_can_unpack(self._c, f, self._m)
        if st != lib.FC_OK:
            raise FrameError(st)
        m = self._m
        return Decoded(KIND[m.kind], m.agent, m.part, m.counter, tuple(m.value[k] for k in range(VALUES_PER_FRAME)))


def counter_tick(counter: int, now: int) -> int:
    """The latest tick <= now whose counter (mod 256) is `counter`."""
    return int(lib.fc_can_counter_tick(counter & 0xFF, now))
