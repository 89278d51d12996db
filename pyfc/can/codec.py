"""The protocol's frames, packed and checked by the C core (fc_can), as python-can Messages."""
from __future__ import annotations

import dataclasses
from typing import Any

import can
import numpy as np
from numpy.typing import ArrayLike

from .. import _backend
from .._core import ffi, lib
from .._status import message, name
from .encoding import DEFAULT, Encoding

SYNC_ID = lib.FC_CAN_ID_SYNC
REFERENCE_ID = lib.FC_CAN_ID_REFERENCE
STATE_ID = lib.FC_CAN_ID_STATE
PART_STRIDE = lib.FC_CAN_STATE_PART_STRIDE
SENSOR_ID = lib.FC_CAN_ID_SENSOR  # processor-in-the-loop (docs/pil.md): + agent
ACTUATOR_ID = lib.FC_CAN_ID_ACTUATOR
MAX_AGENT = lib.FC_CAN_MAX_AGENT
MAX_DATA = lib.FC_CAN_MAX_DATA
KIND = {lib.FC_CAN_KIND_SYNC: "sync", lib.FC_CAN_KIND_REFERENCE: "reference", lib.FC_CAN_KIND_STATE: "state",
        lib.FC_CAN_KIND_SENSOR: "sensor", lib.FC_CAN_KIND_ACTUATOR: "actuator"}
DEFAULT_LSB = 2.0**-12  # int16: +-8; a power of two, so decoded values are exact in double


class FrameError(ValueError):
    """A received frame failed its checks; .reason is the C status name."""

    def __init__(self, status: int):
        super().__init__(f"{message(status)} [{name(status)}]")
        self.reason = name(status)


@dataclasses.dataclass
class Decoded:
    kind: str  # "sync" | "reference" | "state"; decode_pil: "sensor" | "actuator"
    agent: int
    part: int
    counter: int
    values: tuple  # the frame's values: the group's values first .. first + len - 1
    first: int = 0
    invalid: int = 0  # bit k: values[k] arrived as "not available" (out of range at the sender; reads 0)
    c: object = dataclasses.field(default=None, repr=False, compare=False)  # the fc_can_message
    tick: int | None = None  # authenticated frames: the freshness (tick) the MAC verified with


def check(status: int, context: str) -> None:
    """pyfc._status.check for a status of either build (the codes are the same list)."""
    if status != lib.FC_OK:
        raise ValueError(f"{context}: {message(status)} [{name(status)}]")


class Codec:
    """The frames of a network of order n under an Encoding (the C core's fc_can_codec), packed
    and decoded in the arithmetic `real` (pyfc._backend: an agent's own fc_real)."""

    def __init__(self, order: int, encoding: Encoding = DEFAULT, real: str = "float64", auth: Any = None) -> None:
        """auth: a pyfc.can.auth.Auth, or None. With one, every frame is secured (fc_secoc): packed
        with the tick as its freshness (the counter argument is then the tick), decoded given now."""
        self.order, self.encoding, self.auth = int(order), encoding, auth
        if not 1 <= self.order <= lib.FC_MAX_ORDER:
            raise ValueError(f"order must be in 1..{lib.FC_MAX_ORDER}, got {order}")
        self.be = be = _backend.get(real)
        ffi = be.ffi
        self._c = ffi.new("fc_can_codec *")
        check(be.lib.fc_can_codec_init(self._c, encoding.state.layout(self.order, ffi),
                                       encoding.reference.layout(self.order + 1, ffi)),
              f"CAN codec ({encoding.describe()})")
        self.state_parts, self.reference_parts = self._c.state.parts, self._c.reference.parts
        self.state_dlc, self.reference_dlc = self._c.state.dlc, self._c.reference.dlc
        self.fd = bool(self._c.state.fd or self._c.reference.fd)
        self._s = None
        if auth is not None:
            self._s = auth.secoc(be)
            check(be.lib.fc_secoc_check_codec(self._s, self._c), f"authenticated frames ({encoding.describe()})")
            self.fd = True  # secured frames are CAN FD
            self._sec = ffi.new("fc_can_frame *")
            self._tick = ffi.new("long *")
        self.out_of_range = 0  # frames packed with a value sent as "not available"
        self._f = ffi.new("fc_can_frame *")
        self._m = ffi.new("fc_can_message *")
        self._v = ffi.new(f"fc_real[{lib.FC_CAN_MAX_VALUES}]")
        self._oor = ffi.new("unsigned *")

    @staticmethod
    def default_ffi():
        return _backend.get("float64").ffi

    def wire(self, kind: str) -> tuple[int, bool]:
        """(data bytes, fd) of a frame of `kind` ("sync", "reference", "state") on the bus."""
        inner = {"sync": (1, False), "reference": (self.reference_dlc, bool(self._c.reference.fd)),
                 "state": (self.state_dlc, bool(self._c.state.fd))}[kind]
        if self._s is None:
            return inner
        return self.be.lib.fc_secoc_length(inner[0], self.auth.mac_bytes), True

    def _message(self, tick: int | None = None) -> can.Message:
        f = self._f
        if self._s is not None:
            if not 0 <= tick < 2**63:
                raise ValueError(f"an authenticated frame's tick (its freshness) must be in 0..2^63 - 1, got {tick}")
            check(self.be.lib.fc_secoc_protect(self._s, f, tick, self._sec), "authenticated frame")
            f = self._sec
        return can.Message(arbitration_id=f.id, is_extended_id=False, is_fd=bool(f.fd), bitrate_switch=bool(f.fd),
                           dlc=f.dlc, data=bytes(self.be.ffi.buffer(f.data, f.dlc)))

    def sync(self, counter: int) -> can.Message:
        check(self.be.lib.fc_can_pack_sync(counter & 0xFF, self._f), "SYNC frame")
        return self._message(counter)

    def _load(self, values, n: int, what: str) -> None:
        vals = np.asarray(values, dtype=np.float64).ravel()
        if vals.size != n:
            raise ValueError(f"{what}: {n} values, got {vals.size}")
        for k, v in enumerate(vals):
            self._v[k] = v

    def _frames(self, pack, parts: int, context: str, tick: int) -> list[can.Message]:
        out, marked = [], 0
        for part in range(parts):
            check(pack(part), context)
            marked += self._oor[0] != 0
            out.append(self._message(tick))
        self.out_of_range += marked  # counted once every part is packed
        return out

    def reference(self, values: ArrayLike, counter: int) -> list[can.Message]:
        """Every reference frame of y_r..y_r^(n) (n + 1 values)."""
        self._load(values, self.order + 1, "reference frame")
        pack = self.be.lib.fc_can_pack_reference
        return self._frames(lambda p: pack(self._c, p, self._v, counter & 0xFF, self._f, self._oor),
                            self.reference_parts, "reference frame", counter)

    def state(self, agent: int, values: ArrayLike, counter: int) -> list[can.Message]:
        """Every state frame of one agent's x_1..x_n."""
        self._load(values, self.order, f"state frame of agent {agent}")
        pack = self.be.lib.fc_can_pack_state
        return self._frames(lambda p: pack(self._c, agent, p, self._v, counter & 0xFF, self._f, self._oor),
                            self.state_parts, f"state frame of agent {agent}", counter)

    # -- processor-in-the-loop frames (fc_can.h): float32 on CAN FD whatever the network's encoding
    def sensor(self, agent: int, x, counter: int) -> can.Message:
        """The sensor frame of `agent`: its own x_1..x_n (host -> the agent's controller)."""
        self._load(x, self.order, f"sensor frame of agent {agent}")
        check(self.be.lib.fc_can_pack_sensor(int(agent), self.order, self._v, counter & 0xFF, self._f),
              f"sensor frame of agent {agent}")
        return self._plain()

    def actuator(self, agent: int, qu: float, u: float, counter: int) -> can.Message:
        """The actuator frame of `agent`: q(u) and u of its step (the controller -> host)."""
        check(self.be.lib.fc_can_pack_actuator(int(agent), float(qu), float(u), counter & 0xFF, self._f),
              f"actuator frame of agent {agent}")
        return self._plain()

    def _plain(self) -> can.Message:  # never secured: the PIL link is point to point
        f = self._f
        return can.Message(arbitration_id=f.id, is_extended_id=False, is_fd=True, bitrate_switch=True, dlc=f.dlc,
                           data=bytes(self.be.ffi.buffer(f.data, f.dlc)))

    def _frame_from(self, msg: can.Message):
        """The fc_can_frame of a received message (the codec's own buffer); FrameError for what no
        frame of the protocol can be (an extended, remote or error frame, or a bad length)."""
        if msg.is_extended_id or msg.is_remote_frame or msg.is_error_frame:
            raise FrameError(lib.FC_E_CAN_ID)
        if msg.dlc > MAX_DATA or len(msg.data) < msg.dlc:
            raise FrameError(lib.FC_E_CAN_DLC)
        f = self._f
        f.id, f.dlc, f.fd = msg.arbitration_id, msg.dlc, 1 if msg.is_fd else 0
        self.be.ffi.memmove(f.data, bytes(msg.data[: msg.dlc]).ljust(MAX_DATA, b"\0"), MAX_DATA)
        return f

    def decode_pil(self, msg: can.Message) -> Decoded:
        """Checks and decodes a sensor (values x) or actuator frame (values (q(u), u)); FrameError otherwise."""
        st = self.be.lib.fc_can_unpack_pil(self.order, self._frame_from(msg), self._m)
        if st != lib.FC_OK:
            raise FrameError(st)
        m = self._m
        return Decoded(KIND[m.kind], m.agent, 0, m.counter, tuple(m.value[k] for k in range(m.count)), 0, m.invalid)

    def decode(self, msg: can.Message, now: int | None = None) -> Decoded:
        """Checks and decodes; raises FrameError (ID, DLC, CRC; with auth also AUTH) otherwise.
        now: the receiver's tick, which an authenticated codec needs to reconstruct the freshness."""
        f = self._frame_from(msg)
        tick = None
        if self._s is None:
            st = self.be.lib.fc_can_unpack(self._c, f, self._m)
        else:
            if now is None:
                raise TypeError("an authenticated codec decodes a frame given now (the receiver's tick)")
            st = self.be.lib.fc_secoc_unpack(self._s, self._c, f, int(now), self._m, self._tick)
        if st != lib.FC_OK:
            raise FrameError(st)
        if self._s is not None:
            tick = int(self._tick[0])
        m = self._m
        return Decoded(KIND[m.kind], m.agent, m.part, m.counter, tuple(m.value[k] for k in range(m.count)),
                       m.first, m.invalid, self.be.ffi.new("fc_can_message *", m[0]), tick)


def counter_tick(counter: int, now: int) -> int:
    """The latest tick <= now whose counter (mod 256) is `counter`."""
    if not -2**63 <= now < 2**63:
        raise ValueError(f"now must be a tick in [-2**63, 2**63), not {now}")
    tick = ffi.new("long *")
    if lib.fc_can_counter_tick(counter & 0xFF, now, tick) != lib.FC_OK:
        raise ValueError(f"now = {now}: the tick with counter {counter & 0xFF} would lie below the tick range")
    return int(tick[0])
