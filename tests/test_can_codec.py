"""The CAN codec (C core fc_can through pyfc.can.codec), its encodings, and the bus-load arithmetic.

Independent expectations: raw codes by exact decimal rounding (C's round(), halves away from
zero), float32 by Python's struct module, the checks by crccheck's CRC-8 SAE J1850 and
CRC-16/CCITT-FALSE, bit counts by the formulas written out by hand.
"""
import itertools
import math
import struct
from decimal import ROUND_HALF_UP, Decimal

import can
import pytest
from crccheck.crc import Crc8SaeJ1850, Crc16CcittFalse
from hypothesis import given, settings
from hypothesis import strategies as st

from pyfc import scenario
from pyfc._core import ffi, lib
from pyfc.can import busload, codec
from pyfc.can.codec import Codec, FrameError, counter_tick
from pyfc.can.encoding import Encoding, Group, lsb_for_range

LSB = codec.DEFAULT_LSB
BITS = {"int16": 16, "int24": 24}
PER = {"int16": 3, "int24": 2}
LSBS = [LSB, 2.0**-8, 2.0**-20, 1e-3, 0.01, 0.37]

STATE_IDS = [codec.STATE_ID + codec.PART_STRIDE * p + a for p in range(2) for a in range(1, codec.MAX_AGENT + 1)]
REFERENCE_IDS = [codec.REFERENCE_ID + p for p in range(2)]
PROTOCOL_IDS = {codec.SYNC_ID, *REFERENCE_IDS, *STATE_IDS}


def c_round(x: float) -> int:
    """C round(): halves away from zero (Python's round() would round them to even)."""
    return int(Decimal(x).quantize(Decimal(1), rounding=ROUND_HALF_UP))


def top(enc: str) -> int:
    return 2 ** (BITS[enc] - 1) - 1


def expected_raw(v: float, lsb: float, enc: str) -> int:
    """The code sent for v: the rounded count, or the reserved code when it does not fit."""
    r = c_round(v / lsb) if math.isfinite(v / lsb) else None
    return r if r is not None and abs(r) <= top(enc) else -top(enc) - 1


def crc8(frame_id: int, data: bytes) -> int:
    return Crc8SaeJ1850.calc(bytes([frame_id & 0xFF, (frame_id >> 8) & 0x07]) + bytes(data[:-1]))


def crc16(frame_id: int, data: bytes) -> int:
    return Crc16CcittFalse.calc(bytes([frame_id & 0xFF, (frame_id >> 8) & 0x07]) + bytes(data[:-2]))


def with_id(msg: can.Message, frame_id: int, data=None, dlc=None, **kw) -> can.Message:
    data = bytes(msg.data) if data is None else bytes(data)
    dlc = len(data) if dlc is None else dlc
    return can.Message(arbitration_id=frame_id, is_extended_id=kw.pop("is_extended_id", False),
                       is_fd=kw.pop("is_fd", msg.is_fd), data=data[:dlc], dlc=dlc, **kw)


def reason(cdc: Codec, msg: can.Message) -> str:
    with pytest.raises(FrameError) as exc:
        cdc.decode(msg)
    assert isinstance(exc.value, ValueError) and exc.value.reason in str(exc.value)
    return exc.value.reason


def fixed(enc="int16", lsb=LSB):
    """States in enc; the reference int16 (int24 carries at most 4 values, 2 frames)."""
    return Encoding(Group(enc, lsb), Group("int16", LSB))


FD = Encoding(Group("float32"), Group("float32"))


def raw_values(data: bytes, enc: str, count: int) -> list[int]:
    w = BITS[enc] // 8
    return [int.from_bytes(data[w * k: w * k + w], "little", signed=True) for k in range(count)]


# ------------------------------------------------------------------ round trips, byte by byte

@settings(max_examples=300, deadline=None)
@given(data=st.data(), n=st.integers(1, 4), enc=st.sampled_from(["int16", "int24"]), lsb=st.sampled_from(LSBS),
       agent=st.integers(1, codec.MAX_AGENT), counter=st.integers(0, 255))
def test_fixed_point_state_frames(data, n, enc, lsb, agent, counter):
    """Every value in (or beyond) the range: the frame's bytes are the rounded codes (or the reserved code),
    the counter, the CRC-8; decoding gives code * lsb, and "not available" for the reserved code."""
    cdc = Codec(n, fixed(enc, lsb))
    big = (top(enc) + 2) * lsb
    x = data.draw(st.lists(st.floats(-big, big), min_size=n, max_size=n))
    frames = cdc.state(agent, x, counter)
    per = PER[enc]
    assert len(frames) == cdc.state_parts == -(-n // per)
    got, invalid = [], []
    for part, f in enumerate(frames):
        assert (f.arbitration_id, f.dlc, f.is_extended_id, f.is_fd) == (
            codec.STATE_ID + codec.PART_STRIDE * part + agent, 8, False, False)
        used = min(per, n - per * part)
        want = [expected_raw(v, lsb, enc) for v in x[per * part: per * part + used]]
        assert raw_values(bytes(f.data), enc, used) == want
        assert bytes(f.data[BITS[enc] // 8 * used: 6]) == bytes(6 - BITS[enc] // 8 * used)  # unused slots 0
        assert f.data[6] == counter and f.data[7] == crc8(f.arbitration_id, f.data)
        d = cdc.decode(f)
        assert (d.kind, d.agent, d.part, d.counter, d.first) == ("state", agent, part, counter, per * part)
        got += d.values
        invalid += [bool(d.invalid >> k & 1) for k in range(used)]
    for v, g, bad in zip(x, got, invalid):
        r = expected_raw(v, lsb, enc)
        assert bad == (r == -top(enc) - 1)
        assert g == (0.0 if bad else r * lsb)


@settings(max_examples=200, deadline=None)
@given(data=st.data(), n=st.integers(1, 4), counter=st.integers(-1000, 1000))
def test_float32_frames(data, n, counter):
    """CAN FD: the values as IEEE-754 binary32 LE (struct's conversion), the counter, zero padding and the
    CRC-16 in the smallest FD length >= 4 v + 3; the decoded values are those float32s."""
    cdc = Codec(n, FD)
    yr = data.draw(st.lists(st.floats(-3e38, 3e38), min_size=n + 1, max_size=n + 1))
    (f,) = cdc.reference(yr, counter)
    v = n + 1
    length = {2: 12, 3: 16, 4: 20, 5: 24}[v]
    assert (f.arbitration_id, f.dlc, f.is_fd, len(f.data)) == (codec.REFERENCE_ID, length, True, length)
    assert bytes(f.data[: 4 * v]) == struct.pack(f"<{v}f", *yr)
    assert f.data[4 * v] == counter & 0xFF and bytes(f.data[4 * v + 1: -2]) == bytes(length - 4 * v - 3)
    assert int.from_bytes(f.data[-2:], "little") == crc16(f.arbitration_id, f.data)
    d = cdc.decode(f)
    assert (d.kind, d.part, d.counter, d.invalid) == ("reference", 0, counter & 0xFF, 0)
    assert list(d.values) == list(struct.unpack(f"<{v}f", struct.pack(f"<{v}f", *yr)))


def test_float32_beyond_its_range_is_not_available():
    cdc = Codec(2, FD)
    (f,) = cdc.state(7, [1e39, -2.5], 3)
    assert bytes(f.data[:4]) == b"\xff\xff\xff\xff" and cdc.out_of_range == 1
    d = cdc.decode(f)
    assert d.invalid == 1 and d.values == (0.0, -2.5)
    # a finite float32 received as inf or NaN (a forged frame with a valid CRC) is not available either
    for bits in (b"\x00\x00\x80\x7f", b"\x00\x00\xc0\x7f"):
        data = bytearray(f.data)
        data[:4] = bits
        data[-2:] = crc16(f.arbitration_id, data).to_bytes(2, "little")
        d = cdc.decode(with_id(f, f.arbitration_id, data))
        assert d.invalid == 1 and d.values[0] == 0.0


@given(counter=st.integers(-(2**20), 2**20), fd=st.booleans())
def test_sync_round_trip(counter, fd):
    cdc = Codec(2, FD if fd else fixed())
    f = cdc.sync(counter)
    assert (f.arbitration_id, f.dlc, bytes(f.data), f.is_fd) == (codec.SYNC_ID, 1, bytes([counter & 0xFF]), False)
    d = cdc.decode(f)
    assert (d.kind, d.agent, d.part, d.counter, d.values) == ("sync", 0, 0, counter & 0xFF, ())


def test_rounding_is_half_away_from_zero_and_exact_at_the_ends():
    cdc = Codec(1)
    R = top("int16")
    cases = {2.5: 3, -2.5: -3, 0.5: 1, -0.5: -1, 0.49: 0, 1.5: 2, R: R, -R: -R, R + 0.49: R, -R - 0.49: -R}
    for raw, want in cases.items():
        (f,) = cdc.state(1, [raw * LSB], 0)
        assert cdc.decode(f).values[0] == want * LSB, raw
        assert int.from_bytes(f.data[0:2], "little", signed=True) == want


def test_per_value_lsb():
    enc = Encoding(Group("int16", (2.0**-14, 2.0**-12, 2.0**-10)), Group("int24", (2.0**-20, 2.0**-16, 2.0**-16, 1.0)))
    cdc = Codec(3, enc)
    (f,) = cdc.state(2, [1.5, 7.0, 31.0], 9)
    assert raw_values(bytes(f.data), "int16", 3) == [1.5 * 2**14, 7 * 2**12, 31 * 2**10]
    assert cdc.decode(f).values == (1.5, 7.0, 31.0)
    frames = cdc.reference([0.7, 100.0, -100.0, 3.0], 1)
    assert [raw_values(bytes(m.data), "int24", 2) for m in frames] == [[c_round(0.7 * 2**20), 100 * 2**16],
                                                                       [-100 * 2**16, 3]]


# ------------------------------------------------------------------ out of range: sent, marked, counted

@pytest.mark.parametrize("enc", ["int16", "int24"])
@pytest.mark.parametrize("slot", [0, 1, 2, 3])
def test_out_of_range_is_sent_as_the_reserved_code(enc, slot):
    lsb = LSB if enc == "int16" else 2.0**-20
    cdc = Codec(4, fixed(enc, lsb))
    for raw in (top(enc) + 0.5, top(enc) + 1, -top(enc) - 0.5, -top(enc) - 1, 1e30, -1e30):
        x = [0.25] * 4
        x[slot] = raw * lsb
        before = cdc.out_of_range
        frames = cdc.state(5, x, 0)
        assert cdc.out_of_range == before + 1  # one frame carried it
        per = PER[enc]
        m = frames[slot // per]
        assert raw_values(bytes(m.data), enc, 1 + slot % per)[slot % per] == -top(enc) - 1
        d = cdc.decode(m)
        assert d.invalid == 1 << (slot % per) and d.values[slot % per] == 0.0


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_nonfinite_raises(bad):
    for enc in (fixed(), fixed("int24", 2.0**-20), FD):
        cdc = Codec(4, enc)
        for slot in range(4):
            values = [0.0] * 4
            values[slot] = bad
            with pytest.raises(ValueError, match="FC_E_NONFINITE_INPUT"):
                cdc.state(1, values, 0)
            with pytest.raises(ValueError, match="FC_E_NONFINITE_INPUT"):
                cdc.reference(values + [0.0], 0)
        assert cdc.out_of_range == 0


@pytest.mark.parametrize("values", [[0.0, 0.0, math.nan], [math.inf, 1.0, 1.0]])
def test_c_pack_leaves_the_frame_untouched_on_error(values):
    cdc = Codec(3)
    v = ffi.new("fc_real[3]", values)
    oor = ffi.new("unsigned *", 77)
    for pack in (lambda f: lib.fc_can_pack_state(cdc._c, 1, 0, v, 7, f, oor),
                 lambda f: lib.fc_can_pack_reference(cdc._c, 0, v, 7, f, oor)):
        f = ffi.new("fc_can_frame *")
        f.id, f.dlc = 0x555, 3
        for i in range(codec.MAX_DATA):
            f.data[i] = 0xA5
        assert pack(f) == lib.FC_E_NONFINITE_INPUT
        assert (f.id, f.dlc, bytes(f.data), oor[0]) == (0x555, 3, b"\xa5" * codec.MAX_DATA, 77)


@pytest.mark.parametrize("state, reference, order, status", [
    (Group("int16", 0.0), Group(), 2, "FC_E_CAN_LSB"), (Group("int16", -LSB), Group(), 2, "FC_E_CAN_LSB"),
    (Group("int16", math.nan), Group(), 2, "FC_E_CAN_LSB"), (Group(), Group("int24", math.inf), 2, "FC_E_CAN_LSB"),
    (Group("int16", (LSB, 0.0)), Group(), 2, "FC_E_CAN_LSB"),
    # regression (fuzzing, F2): the top code times lsb overflowed to +-inf on unpack
    (Group("int16", 1e304), Group(), 2, "FC_E_CAN_LSB"), (Group(), Group("int24", 2.2e301), 2, "FC_E_CAN_LSB"),
    (Group(), Group("int24"), 4, "FC_E_CAN_VALUES")])  # 5 reference values would need 3 int24 frames
def test_codec_rejects_bad_layouts(state, reference, order, status):
    with pytest.raises(ValueError, match=status):
        Codec(order, Encoding(state, reference))


def test_encoding_refuses_bad_choices():
    with pytest.raises(ValueError, match="encoding must be one of"):
        Group("int32")
    with pytest.raises(ValueError, match="float32 group has no lsb"):
        Group("float32", LSB)
    with pytest.raises(ValueError, match="one value or 3"):
        Codec(3, Encoding(Group("int16", (LSB, LSB)), Group()))
    for order in (0, 5):
        with pytest.raises(ValueError, match="order must be in 1..4"):
            Codec(order)


def test_bad_agent():
    cdc = Codec(1)
    for agent in (0, codec.MAX_AGENT + 1, -1):
        with pytest.raises(ValueError, match="FC_E_CAN_AGENT"):
            cdc.state(agent, [0.0], 0)


def test_wrong_number_of_values_raises():
    cdc = Codec(2)
    for n in (1, 3):
        with pytest.raises(ValueError, match="2 values"):
            cdc.state(1, [0.0] * n, 0)
    with pytest.raises(ValueError, match="3 values"):
        cdc.reference([0.0] * 2, 0)


@pytest.mark.parametrize("enc, value_range, lsb", [("int16", 8.0, 2.0**-11), ("int16", 7.99, 2.0**-12),
                                                   ("int16", 2.0, 2.0**-13), ("int16", 1.9999, 2.0**-14),
                                                   ("int24", 8.0, 2.0**-19), ("int24", 1.0, 2.0**-22),
                                                   ("int16", 1e-3, 2.0**-24)])
def test_lsb_for_range_is_the_finest_power_of_two_that_reaches_it(enc, value_range, lsb):
    got = lsb_for_range(enc, value_range)
    assert got == lsb
    assert top(enc) * got >= value_range > top(enc) * got / 2


# ------------------------------------------------------------------ frames the decoder refuses

def sample_frames(enc):
    cdc = Codec(4, enc)
    frames = []
    for agent, values, counter in [(1, [0.0, 0.0, 0.0, 0.0], 0), (2, [1.5, -2.25, 0.5, 0.1], 17),
                                   (3, [7.9, -7.9, 0.001, -3.3], 255), (codec.MAX_AGENT, [-0.0001, 0, 0, 1], 128),
                                   (64, [4.0, 4.0, 4.0, 4.0], 99)]:
        frames += cdc.state(agent, values, counter)
    frames += cdc.reference([0.1, -0.2, 0.3, -0.4, 0.5], 42)
    return cdc, frames


ENCODINGS = [fixed(), fixed("int24", 2.0**-20), FD]
ENC_IDS = ["int16", "int24", "float32"]


@pytest.mark.parametrize("enc", ENCODINGS, ids=ENC_IDS)
def test_every_single_bit_flip_is_rejected_by_the_crc(enc):
    cdc, frames = sample_frames(enc)
    assert len(frames) >= 6
    for f in frames:
        cdc.decode(f)  # the intact frame is fine
        check = crc16 if f.is_fd else crc8
        for bit in range(8 * f.dlc):
            data = bytearray(f.data)
            data[bit // 8] ^= 1 << (bit % 8)
            assert reason(cdc, with_id(f, f.arbitration_id, data)) == "FC_E_CAN_CRC", (hex(f.arbitration_id), bit)
            stored = int.from_bytes(data[-2:], "little") if f.is_fd else data[-1]
            assert check(f.arbitration_id, data) != stored


@pytest.mark.parametrize("enc", ENCODINGS, ids=ENC_IDS)
def test_relabelled_state_frame_is_rejected_by_the_crc(enc):
    cdc, frames = sample_frames(enc)
    ids = [i for i in STATE_IDS if (i - codec.STATE_ID) // codec.PART_STRIDE < cdc.state_parts]
    for f in (f for f in frames if f.arbitration_id in ids):
        for other in ids:
            if other != f.arbitration_id:
                assert reason(cdc, with_id(f, other)) == "FC_E_CAN_CRC", (hex(f.arbitration_id), hex(other))


def test_no_relabel_of_a_value_frame_passes_the_crc():
    """CRC-8 is affine, so whether two IDs share it for every payload depends only on ID xor ID.
    REFERENCE_0/1 would collide with STATE_115_0/STATE_114_0 (xor 0x183): that is why agents stop
    at FC_CAN_MAX_AGENT = 113. Among the protocol's IDs, no relabelled classic frame passes; the
    CRC-16 of FD frames has no collision among any 11-bit IDs."""
    assert codec.MAX_AGENT == 113
    data = bytes(range(1, 9))
    value_ids = REFERENCE_IDS + STATE_IDS
    collide = {(a, b) for a, b in itertools.combinations(value_ids, 2) if crc8(a, data) == crc8(b, data)}
    assert collide == set()
    beyond = [codec.STATE_ID + a for a in (114, 115)]
    assert {crc8(i, data) for i in beyond} == {crc8(i, data) for i in REFERENCE_IDS}
    fd = bytes(range(1, 17))
    assert len({crc16(i, fd) for i in range(0x800)}) == 0x800


@pytest.mark.parametrize("enc", ENCODINGS, ids=ENC_IDS)
def test_value_frame_with_wrong_length_or_format_is_rejected(enc):
    cdc, frames = sample_frames(enc)
    for f in frames:
        for dlc in [d for d in (0, 1, 7, 8, 12, 16, 20, 24, 32) if d != f.dlc and d <= len(f.data)]:
            assert reason(cdc, with_id(f, f.arbitration_id, dlc=dlc)) == "FC_E_CAN_DLC"
        if f.dlc <= 8:  # the same bytes in the other format
            assert reason(cdc, with_id(f, f.arbitration_id, is_fd=not f.is_fd)) == "FC_E_CAN_DLC"


@pytest.mark.parametrize("dlc", [0, 2, 3, 7, 8])
def test_sync_with_wrong_dlc_or_as_fd_is_rejected(dlc):
    cdc = Codec(2)
    assert reason(cdc, with_id(cdc.sync(3), codec.SYNC_ID, data=bytes(8), dlc=dlc)) == "FC_E_CAN_DLC"
    assert reason(cdc, with_id(cdc.sync(3), codec.SYNC_ID, is_fd=True)) == "FC_E_CAN_DLC"


@pytest.mark.parametrize("frame_id", [0x7FF, 0x100, 0x180, 0x000, 0x07F, 0x081, 0x0EF, 0x0F2, 0x200, 0x280])
def test_ids_outside_the_protocol_are_rejected(frame_id):
    cdc = Codec(4)
    for dlc in (1, 8):
        data = bytes(7) + bytes([crc8(frame_id, bytes(8))])
        assert reason(cdc, with_id(cdc.sync(0), frame_id, data=data[:dlc])) == "FC_E_CAN_ID"


@pytest.mark.parametrize("order", [2, 4])
def test_every_11_bit_id_exhaustively(order):
    """With a well-formed payload, exactly the IDs of this layout's parts decode; every other is FC_E_CAN_ID
    (with one frame per state and reference, the part-1 IDs are not this network's)."""
    cdc = Codec(order)
    ids = {codec.SYNC_ID} | {i for i in REFERENCE_IDS if i - codec.REFERENCE_ID < cdc.reference_parts} | {
        i for i in STATE_IDS if (i - codec.STATE_ID) // codec.PART_STRIDE < cdc.state_parts}
    assert len(ids) == 1 + cdc.reference_parts + codec.MAX_AGENT * cdc.state_parts
    for frame_id in range(0x800):
        payload = bytes([1, 2, 3, 4, 5, 6, 7])
        data = payload + bytes([crc8(frame_id, payload + b"\0")]) if frame_id != codec.SYNC_ID else b"\x07"
        msg = with_id(cdc.sync(0), frame_id, data=data)
        if frame_id in ids:
            cdc.decode(msg)
        else:
            assert reason(cdc, msg) == "FC_E_CAN_ID", hex(frame_id)


def test_extended_and_remote_frames_are_rejected():
    cdc, frames = sample_frames(fixed())
    for f in frames + [cdc.sync(1)]:
        for frame_id in (f.arbitration_id, f.arbitration_id | 0x1000_0000, 0x1FFF_FFFF):
            assert reason(cdc, with_id(f, frame_id, is_extended_id=True)) == "FC_E_CAN_ID"
        remote = can.Message(arbitration_id=f.arbitration_id, is_extended_id=False, is_remote_frame=True, dlc=f.dlc)
        assert reason(cdc, remote) == "FC_E_CAN_ID"


# ------------------------------------------------------------------ counter_tick

def brute_force_tick(counter: int, now: int) -> int:
    return max(t for t in range(now - 255, now + 1) if t % 256 == counter)


@given(counter=st.integers(0, 255), now=st.integers(0, 2**40))
def test_counter_tick_is_the_latest_tick_with_that_counter(counter, now):
    t = counter_tick(counter, now)
    assert t == brute_force_tick(counter, now)
    assert t <= now and now - t < 256 and t % 256 == counter


def test_counter_tick_refuses_a_tick_below_the_range():
    # regression (fuzzing, F1): the C core computed LONG_MIN - back, a signed overflow
    lo = -2**63
    assert counter_tick(0, lo) == lo
    with pytest.raises(ValueError, match="below the tick range"):
        counter_tick(1, lo)
    with pytest.raises(ValueError, match="now must be a tick"):
        counter_tick(0, 2**63)


def test_counter_tick_exhaustive_near_zero():
    for counter in range(256):
        for now in range(0, 600):
            assert counter_tick(counter, now) == brute_force_tick(counter, now)
    assert counter_tick(0, 0) == 0 and counter_tick(255, 255) == 255 and counter_tick(0, 255) == 0
    assert counter_tick(255, 0) == -1  # the tick before the first: counter 255 has not been seen yet


def test_counter_tick_negative_now():
    assert counter_tick(255, -255) == brute_force_tick(255, -255)  # -256; the C core returns -1


# ------------------------------------------------------------------ bus load

def worst_case_bits(dlc):
    return 47 + 8 * dlc + math.floor((34 + 8 * dlc - 1) / 4)


def test_frame_bits_by_hand():
    assert busload.frame_bits(0) == 47 + 0 + 8 == 55   # floor(33 / 4) = 8 stuff bits
    assert busload.frame_bits(1) == 47 + 8 + 10 == 65  # floor(41 / 4) = 10
    assert busload.frame_bits(8) == 47 + 64 + 24 == 135  # floor(97 / 4) = 24
    for dlc in range(9):
        assert busload.frame_bits(dlc) == worst_case_bits(dlc)


def test_fd_frame_bits_by_hand():
    # 12 bytes: 17 + 4 stuff + 13 nominal; 5 + 96 data + (floor(117 / 4) - 4) = 25 stuff + 27 CRC field
    assert busload.fd_frame_bits(12) == (34, 5 + 96 + 25 + 27)
    # 24 bytes: CRC-21, 32-bit CRC field; stuff floor(213 / 4) = 53, 49 of them in the data phase
    assert busload.fd_frame_bits(24) == (34, 5 + 192 + 49 + 32)
    (rn, rd), (sn, sd) = busload.fd_frame_bits(20), busload.fd_frame_bits(16)
    r = busload.load(3, 3, dt=0.01, cdc=Codec(3, FD), data_bitrate=4e6)
    # SYNC (classic) + one FD reference frame (20 bytes for 4 values) + 3 FD state frames (16 bytes for 3)
    assert busload.per_tick(3, 3, cdc=Codec(3, FD)) == [(1, False), (20, True)] + [(16, True)] * 3
    assert r["frames_per_s"] == 500 and r["fd"] is True and r["data_bitrate"] == 4e6
    assert r["bits_per_s"] == pytest.approx((65 + rn + rd + 3 * (sn + sd)) * 100)
    assert r["load_percent"] == pytest.approx(100 * (65 + rn + 3 * sn) * 100 / 1e6 + 100 * (rd + 3 * sd) * 100 / 4e6)


def test_busload_example1_by_hand():
    scn = scenario.load("example1")
    assert (scn.n_agents, scn.order) == (3, 2)
    assert busload.per_tick(3, 2) == [(1, False)] + [(8, False)] * 4  # SYNC, one reference frame, three states
    r = busload.load(scn.n_agents, scn.order, dt=0.01)
    bits_per_tick = 65 + 135 + 3 * 135  # = 605
    assert r["frames_per_s"] == pytest.approx(5 * 100)
    assert r["bits_per_s"] == pytest.approx(bits_per_tick * 100) == 60_500
    assert r["bitrate"] == 1_000_000
    assert r["load_percent"] == pytest.approx(6.05)
    assert r["fits"] is True and "fd" not in r


def test_busload_order4_needs_two_frames_each():
    assert busload.per_tick(3, 4) == [(1, False)] + [(8, False)] * 8
    assert busload.per_tick(3, 4, pinned=False) == [(1, False)] + [(8, False)] * 6
    # n = 3: int24 states need two frames each (2 + 1 values), the 4 int16 reference values two (3 + 1)
    assert busload.per_tick(3, 3, cdc=Codec(3, fixed("int24", 2.0**-20))) == [(1, False)] + [(8, False)] * 8
    r = busload.load(3, 4, dt=0.001, bitrate=500_000)
    assert r["bits_per_s"] == pytest.approx((65 + 8 * 135) * 1000)
    assert r["fits"] is False  # 1.145 Mbit/s on a 500 kbit/s bus
