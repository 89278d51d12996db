"""The CAN codec (C core fc_can through pyfc.can.codec) and the bus-load arithmetic."""
import itertools
import math
from decimal import ROUND_HALF_UP, Decimal

import can
import pytest
from crccheck.crc import Crc8SaeJ1850
from hypothesis import given, settings
from hypothesis import strategies as st

from pyfc import scenario
from pyfc._core import ffi, lib
from pyfc.can import busload, codec
from pyfc.can.codec import Codec, FrameError, counter_tick

LSB = codec.DEFAULT_LSB
PER = codec.VALUES_PER_FRAME
RAW_MIN, RAW_MAX = -(2**15), 2**15 - 1
LSBS = [LSB, 2.0**-8, 1e-3, 0.01, 0.37]

STATE_IDS = [codec.STATE_ID + codec.PART_STRIDE * p + a for p in range(2) for a in range(1, codec.MAX_AGENT + 1)]
REFERENCE_IDS = [codec.REFERENCE_ID + p for p in range(2)]
PROTOCOL_IDS = {codec.SYNC_ID, *REFERENCE_IDS, *STATE_IDS}


def c_round(x: float) -> int:
    """C round(): halves away from zero (Python's round() would round them to even)."""
    return int(Decimal(x).quantize(Decimal(1), rounding=ROUND_HALF_UP))


def quantized(v: float, lsb: float) -> float:
    return c_round(v / lsb) * lsb


def crc(frame_id: int, data: bytes) -> int:
    return Crc8SaeJ1850.calc(bytes([frame_id & 0xFF, (frame_id >> 8) & 0x07]) + bytes(data[:7]))


def with_id(msg: can.Message, frame_id: int, data=None, dlc=None, **kw) -> can.Message:
    data = bytes(msg.data) if data is None else bytes(data)
    dlc = len(data) if dlc is None else dlc
    return can.Message(arbitration_id=frame_id, is_extended_id=kw.pop("is_extended_id", False),
                       data=data[:dlc], dlc=dlc, **kw)


def reason(cdc: Codec, msg: can.Message) -> str:
    with pytest.raises(FrameError) as exc:
        cdc.decode(msg)
    assert isinstance(exc.value, ValueError) and exc.value.reason in str(exc.value)
    return exc.value.reason


def values_in_range(lsb, n):
    return st.lists(st.floats(RAW_MIN * lsb, RAW_MAX * lsb), min_size=n, max_size=n)


# ------------------------------------------------------------------ round trips

@settings(max_examples=300, deadline=None)
@given(data=st.data(), n=st.integers(1, 4), lsb=st.sampled_from(LSBS), agent=st.integers(1, codec.MAX_AGENT),
       counter=st.integers(0, 255))
def test_state_round_trip(data, n, lsb, agent, counter):
    cdc = Codec(state_lsb=lsb, reference_lsb=1.0)
    x = data.draw(values_in_range(lsb, n))
    frames = cdc.state(agent, x, counter)
    assert len(frames) == codec.parts(n) == (1 if n <= 3 else 2)
    got = []
    for part, f in enumerate(frames):
        assert (f.arbitration_id, f.dlc, f.is_extended_id) == (codec.STATE_ID + codec.PART_STRIDE * part + agent, 8, False)
        assert f.data[6] == counter and f.data[7] == crc(f.arbitration_id, f.data)
        d = cdc.decode(f)
        assert (d.kind, d.agent, d.part, d.counter) == ("state", agent, part, counter)
        used = min(PER, n - PER * part)
        assert all(v == 0.0 for v in d.values[used:])  # unused slots are zero
        got += d.values[:used]
    assert got == [quantized(v, lsb) for v in x]


@settings(max_examples=300, deadline=None)
@given(data=st.data(), n=st.integers(1, 4), lsb=st.sampled_from(LSBS), counter=st.integers(-1000, 1000))
def test_reference_round_trip(data, n, lsb, counter):
    cdc = Codec(state_lsb=1.0, reference_lsb=lsb)
    yr = data.draw(values_in_range(lsb, n + 1))
    frames = cdc.reference(yr, counter)
    assert len(frames) == codec.parts(n + 1) == (1 if n <= 2 else 2)
    got = []
    for part, f in enumerate(frames):
        assert (f.arbitration_id, f.dlc) == (codec.REFERENCE_ID + part, 8)
        d = cdc.decode(f)
        assert (d.kind, d.agent, d.part, d.counter) == ("reference", 0, part, counter & 0xFF)
        got += d.values[:min(PER, n + 1 - PER * part)]
    assert got == [quantized(v, lsb) for v in yr]


@given(counter=st.integers(-(2**20), 2**20))
def test_sync_round_trip(counter):
    cdc = Codec()
    f = cdc.sync(counter)
    assert (f.arbitration_id, f.dlc, bytes(f.data)) == (codec.SYNC_ID, 1, bytes([counter & 0xFF]))
    d = cdc.decode(f)
    assert (d.kind, d.agent, d.part, d.counter, d.values) == ("sync", 0, 0, counter & 0xFF, (0.0, 0.0, 0.0))


def test_rounding_is_half_away_from_zero_and_exact_at_the_ends():
    cdc = Codec()
    cases = {2.5: 3, -2.5: -3, 0.5: 1, -0.5: -1, 0.49: 0, 1.5: 2, RAW_MAX: RAW_MAX, RAW_MIN: RAW_MIN,
             RAW_MAX + 0.49: RAW_MAX, RAW_MIN - 0.49: RAW_MIN}
    for raw, want in cases.items():
        (f,) = cdc.state(1, [raw * LSB], 0)
        assert cdc.decode(f).values[0] == want * LSB, raw
        assert int.from_bytes(f.data[0:2], "little", signed=True) == want


# ------------------------------------------------------------------ values the codec refuses

@pytest.mark.parametrize("raw", [RAW_MAX + 0.5, RAW_MAX + 1, RAW_MIN - 0.5, RAW_MIN - 1, 1e9, -1e9])
@pytest.mark.parametrize("slot", [0, 1, 2, 3])
def test_out_of_range_raises_and_sends_nothing(raw, slot):
    cdc = Codec()
    for pack in (lambda v: cdc.state(5, v, 0), lambda v: cdc.reference(v, 0)):
        values = [0.25] * 4
        values[slot] = raw * LSB
        with pytest.raises(ValueError, match=r"int16 range.*FC_E_CAN_RANGE") as exc:
            pack(values)
        assert not isinstance(exc.value, FrameError)


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_nonfinite_raises(bad):
    cdc = Codec()
    for values in ([bad], [0.0, bad], [0.0, 0.0, 0.0, bad]):
        with pytest.raises(ValueError, match="FC_E_NONFINITE_INPUT"):
            cdc.state(1, values, 0)
        with pytest.raises(ValueError, match="FC_E_NONFINITE_INPUT"):
            cdc.reference(values, 0)


@pytest.mark.parametrize("values, status", [([0.0, 8.0, 0.0], "FC_E_CAN_RANGE"),
                                            ([-8.0002, 0.0, 0.0], "FC_E_CAN_RANGE"),
                                            ([0.0, 0.0, math.nan], "FC_E_NONFINITE_INPUT")])
def test_c_pack_leaves_the_frame_untouched_on_error(values, status):
    c = ffi.new("fc_can_codec *")
    assert lib.fc_can_codec_init(c, LSB, LSB) == lib.FC_OK
    v = ffi.new("fc_real[3]", values)
    for pack in (lambda f: lib.fc_can_pack_state(c, 1, 0, v, 3, 7, f),
                 lambda f: lib.fc_can_pack_reference(c, 0, v, 3, 7, f)):
        f = ffi.new("fc_can_frame *")
        f.id, f.dlc = 0x555, 3
        for i in range(8):
            f.data[i] = 0xA5
        assert pack(f) == getattr(lib, status)
        assert (f.id, f.dlc, bytes(f.data)) == (0x555, 3, b"\xa5" * 8)


@pytest.mark.parametrize("state_lsb, reference_lsb", [(0.0, LSB), (-LSB, LSB), (math.nan, LSB), (math.inf, LSB),
                                                      (LSB, 0.0), (LSB, -1.0), (LSB, math.nan), (LSB, -math.inf)])
def test_codec_rejects_bad_lsb(state_lsb, reference_lsb):
    with pytest.raises(ValueError, match="FC_E_CAN_LSB"):
        Codec(state_lsb, reference_lsb)


def test_bad_agent():
    cdc = Codec()
    for agent in (0, codec.MAX_AGENT + 1, -1):
        with pytest.raises(ValueError, match="FC_E_CAN_AGENT"):
            cdc.state(agent, [0.0], 0)


@pytest.mark.parametrize("n", [0, 7])
def test_wrong_number_of_values_raises(n):
    cdc = Codec()
    with pytest.raises(ValueError):
        cdc.state(1, [0.0] * n, 0)
    with pytest.raises(ValueError):
        cdc.reference([0.0] * n, 0)


# ------------------------------------------------------------------ frames the decoder refuses

def sample_frames():
    cdc = Codec()
    frames = []
    for agent, values, counter in [(1, [0.0, 0.0, 0.0], 0), (2, [1.5, -2.25], 17), (3, [7.9, -8.0, 0.001, -3.3], 255),
                                   (codec.MAX_AGENT, [-0.0001], 128), (64, [4.0, 4.0, 4.0, 4.0], 99)]:
        frames += cdc.state(agent, values, counter)
    frames += cdc.reference([0.1, -0.2, 0.3, -0.4, 0.5], 42)
    return cdc, frames


def test_every_single_bit_flip_is_rejected_by_the_crc():
    cdc, frames = sample_frames()
    assert len(frames) >= 8
    for f in frames:
        cdc.decode(f)  # the intact frame is fine
        for bit in range(64):
            data = bytearray(f.data)
            data[bit // 8] ^= 1 << (bit % 8)
            assert reason(cdc, with_id(f, f.arbitration_id, data)) == "FC_E_CAN_CRC", (hex(f.arbitration_id), bit)
            assert crc(f.arbitration_id, data) != data[7]


def test_relabelled_state_frame_is_rejected_by_the_crc():
    cdc, frames = sample_frames()
    for f in (f for f in frames if f.arbitration_id in STATE_IDS):
        for other in STATE_IDS:
            if other != f.arbitration_id:
                assert reason(cdc, with_id(f, other)) == "FC_E_CAN_CRC", (hex(f.arbitration_id), hex(other))


def test_no_relabel_of_a_value_frame_passes_the_crc():
    """The CRC is affine, so whether two IDs share it for every payload depends only on
    ID xor ID. REFERENCE_0/1 would collide with STATE_115_0/STATE_114_0 (xor 0x183):
    that is why agents stop at FC_CAN_MAX_AGENT = 113. Among the protocol's IDs, no
    relabelled frame passes."""
    assert codec.MAX_AGENT == 113
    data = bytes(range(1, 8))
    value_ids = REFERENCE_IDS + STATE_IDS
    collide = {(a, b) for a, b in itertools.combinations(value_ids, 2) if crc(a, data) == crc(b, data)}
    assert collide == set()
    beyond = [codec.STATE_ID + a for a in (114, 115)]
    assert {crc(i, data) for i in beyond} == {crc(i, data) for i in REFERENCE_IDS}


@pytest.mark.parametrize("dlc", range(0, 8))
def test_value_frame_with_wrong_dlc_is_rejected(dlc):
    cdc, frames = sample_frames()
    for f in frames:
        assert reason(cdc, with_id(f, f.arbitration_id, dlc=dlc)) == "FC_E_CAN_DLC"


@pytest.mark.parametrize("dlc", [0, 2, 3, 7, 8])
def test_sync_with_wrong_dlc_is_rejected(dlc):
    cdc = Codec()
    assert reason(cdc, with_id(cdc.sync(3), codec.SYNC_ID, data=bytes(8), dlc=dlc)) == "FC_E_CAN_DLC"


@pytest.mark.parametrize("frame_id", [0x7FF, 0x100, 0x180, 0x000, 0x07F, 0x081, 0x0EF, 0x0F2, 0x200, 0x280])
def test_ids_outside_the_protocol_are_rejected(frame_id):
    cdc = Codec()
    for dlc in (1, 8):
        data = bytes(7) + bytes([crc(frame_id, bytes(7))])
        assert reason(cdc, with_id(cdc.sync(0), frame_id, data=data[:dlc])) == "FC_E_CAN_ID"


def test_every_11_bit_id_exhaustively():
    """With a well-formed payload, exactly the protocol's IDs decode; every other is FC_E_CAN_ID."""
    cdc = Codec()
    for frame_id in range(0x800):
        payload = bytes([1, 2, 3, 4, 5, 6, 7])
        data = payload + bytes([crc(frame_id, payload)]) if frame_id != codec.SYNC_ID else b"\x07"
        msg = with_id(cdc.sync(0), frame_id, data=data)
        if frame_id in PROTOCOL_IDS:
            cdc.decode(msg)
        else:
            assert reason(cdc, msg) == "FC_E_CAN_ID", hex(frame_id)


def test_extended_and_remote_frames_are_rejected():
    cdc, frames = sample_frames()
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


def test_busload_example1_by_hand():
    scn = scenario.load("example1")
    assert (scn.n_agents, scn.order) == (3, 2)
    assert busload.per_tick(3, 2) == [1, 8, 8, 8, 8]  # SYNC, one reference frame, three state frames
    r = busload.load(scn.n_agents, scn.order, dt=0.01)
    bits_per_tick = 65 + 135 + 3 * 135  # = 605
    assert r["frames_per_s"] == pytest.approx(5 * 100)
    assert r["bits_per_s"] == pytest.approx(bits_per_tick * 100) == 60_500
    assert r["bitrate"] == 1_000_000
    assert r["load_percent"] == pytest.approx(6.05)
    assert r["fits"] is True


def test_busload_order4_needs_two_frames_each():
    assert busload.per_tick(3, 4) == [1, 8, 8] + [8] * 6
    assert busload.per_tick(3, 4, pinned=False) == [1] + [8] * 6
    r = busload.load(3, 4, dt=0.001, bitrate=500_000)
    assert r["bits_per_s"] == pytest.approx((65 + 8 * 135) * 1000)
    assert r["fits"] is False  # 1.145 Mbit/s on a 500 kbit/s bus
