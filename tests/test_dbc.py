"""The DBC description of the protocol (pyfc.can.dbc) against the C codec and tools.

(a) the shipped DBC files are what pyfc.can.dbc generates now from their scenarios' encodings;
(b) cantools decodes every frame kind of every encoding (int16, int24, float32 on CAN FD) to the
    C decoder's values, and the reserved code to "OutOfRange";
(c) the CRC signal equals an independent CRC (crccheck: CRC-8 SAE J1850, CRC-16/CCITT-FALSE);
(d) ``python -m cantools decode`` reads a candump log written by python-can, FD frames included.
"""
import math
import pathlib
import re
import subprocess
import sys
from importlib import resources

import can
import cantools
import numpy as np
import pytest
from crccheck.crc import Crc8SaeJ1850, Crc16CcittFalse
from hypothesis import given, settings
from hypothesis import strategies as st

from pyfc import scenario
from pyfc.can import codec, dbc
from pyfc.can.codec import Codec
from pyfc.can.encoding import Encoding, Group

ROOT = pathlib.Path(__file__).resolve().parents[1]
SOURCE_DIR = ROOT / "pyfc" / "can"
LSB = codec.DEFAULT_LSB
BITS = {"int16": 16, "int24": 24}

ENCODINGS = {
    "int16": Encoding(Group("int16", LSB), Group("int16", LSB)),
    "int16-per-value": None,  # per_value(order)
    "int24": Encoding(Group("int24", 2.0**-20), Group("int16", LSB)),
    "float32": Encoding(Group("float32"), Group("float32")),
    "mixed": Encoding(Group("float32"), Group("int24", 2.0**-18)),
}
STATE_LSBS, REFERENCE_LSBS = (2.0**-14, 2.0**-12, 2.0**-10, 2.0**-8), (2.0**-12, 2.0**-8, 2.0**-4, 1.0, 2.0**-20)


def encoding(name: str, order: int) -> Encoding:
    if name == "int16-per-value":  # a different lsb for every value
        return Encoding(Group("int16", STATE_LSBS[:order]), Group("int16", REFERENCE_LSBS[: order + 1]))
    return ENCODINGS[name]


def parse(text: str) -> cantools.database.Database:
    return cantools.database.load_string(text, "dbc")


def signal_key(s):
    return (s.name, s.start, s.length, s.byte_order, s.is_signed, s.is_float, s.scale, s.offset, s.minimum,
            s.maximum, dict(s.choices or {}))


def message_key(m):
    return (m.frame_id, m.name, m.length, m.is_extended_frame, m.is_fd, tuple(m.senders),
            tuple(sorted(signal_key(s) for s in m.signals)))


def crc_independent(frame_id: int, data: bytes, fd: bool) -> int:
    head = bytes([frame_id & 0xFF, (frame_id >> 8) & 0x07])
    return Crc16CcittFalse.calc(head + bytes(data[:-2])) if fd else Crc8SaeJ1850.calc(head + bytes(data[:-1]))


def order_for(enc: Encoding, order: int) -> int:
    """The highest order <= `order` the encoding carries (int24 carries at most 4 values per group)."""
    while order > 1 and ((enc.state.encoding == "int24" and order > 4)
                         or (enc.reference.encoding == "int24" and order + 1 > 4)):
        order -= 1
    return order


# ------------------------------------------------------------------ (a) shipped files

def test_crccheck_is_the_j1850_and_ccitt_false_crc():
    assert Crc8SaeJ1850.calc(b"123456789") == 0x4B
    assert Crc16CcittFalse.calc(b"123456789") == 0x29B1


@pytest.mark.parametrize("fname, name, n_agents, order, fd",
                         [("pyfc_example1.dbc", "example1", 3, 2, False), ("pyfc_example2.dbc", "example2", 3, 3, True)])
def test_shipped_dbc_equals_generated(fname, name, n_agents, order, fd):
    assert dbc.SHIPPED[fname] == name
    scn = scenario.load(name)
    assert (scn.n_agents, scn.order) == (n_agents, order)
    path = SOURCE_DIR / fname
    shipped_text = path.read_bytes().decode()
    generated = dbc.for_scenario(scn)
    regen = f"regenerate: python -m pyfc.can.dbc {name} -o pyfc/can/{fname}"
    # the text, line endings aside (git may normalise them)
    assert shipped_text.splitlines() == generated.as_dbc_string().splitlines(), regen
    assert generated.as_dbc_string() == dbc.dbc_text(n_agents, order, scn.can)
    # and the parsed databases, message by message, the CAN FD flag included
    shipped, gen = cantools.database.load_file(str(path)), parse(generated.as_dbc_string())
    assert [message_key(m) for m in shipped.messages] == [message_key(m) for m in gen.messages], regen
    assert [message_key(m) for m in shipped.messages] == [message_key(m) for m in generated.messages], regen
    assert [n.name for n in shipped.nodes] == ["MASTER"] + [f"AGENT_{a}" for a in range(1, n_agents + 1)]
    assert {m.is_fd for m in shipped.messages if m.name != "SYNC"} == {fd}


@pytest.mark.parametrize("fname", sorted(dbc.SHIPPED))
def test_shipped_dbc_is_installed(fname):
    """The wheel carries the DBC files (pyproject package-data "pyfc.can" = ["*.dbc"])."""
    res = resources.files("pyfc.can") / fname
    assert res.is_file(), f"{fname} is not in the installed pyfc.can package (package-data missing?)"
    assert res.read_bytes().decode().splitlines() == (SOURCE_DIR / fname).read_bytes().decode().splitlines()


@pytest.mark.parametrize("enc_name", sorted(ENCODINGS))
@pytest.mark.parametrize("order", [1, 2, 3, 4])
def test_database_layout(enc_name, order):
    order = order_for(encoding(enc_name, order), order)
    enc = encoding(enc_name, order)
    cdc = Codec(order, enc)
    db = parse(dbc.dbc_text(4, order, enc))
    ids = [m.frame_id for m in db.messages]
    assert ids == ([codec.SYNC_ID] + [codec.REFERENCE_ID + p for p in range(cdc.reference_parts)]
                   + [codec.STATE_ID + codec.PART_STRIDE * p + a for a in range(1, 5) for p in range(cdc.state_parts)])
    sync = db.get_message_by_name("SYNC")
    assert (sync.length, sync.is_fd, [signal_key(s)[:7] for s in sync.signals]) == (
        1, False, [("Counter", 0, 8, "little_endian", False, False, 1)])
    for group, prefix, n, names in ((enc.reference, "REFERENCE", order + 1, [f"yr_d{j}" for j in range(order + 1)]),
                                    (enc.state, "STATE_3", order, [f"x{j + 1}" for j in range(order)])):
        fd = group.encoding == "float32"
        width = 4 if fd else BITS[group.encoding] // 8
        per = n if fd else 6 // width
        seen = []
        for p in range(-(-n // per)):
            m = db.get_message_by_name(f"{prefix}_{p}")
            assert m.is_fd == fd and m.length == (min(L for L in (8, 12, 16, 20, 24, 32) if L >= 4 * n + 3) if fd else 8)
            sig = {s.name: s for s in m.signals}
            assert (sig["Counter"].start, sig["Counter"].length) == (8 * width * per, 8)
            assert (sig["CRC"].start, sig["CRC"].length) == ((8 * m.length - 16, 16) if fd else (56, 8))
            assert ("CCITT" if fd else "SAE J1850") in sig["CRC"].comment
            for k, nm in enumerate(names[per * p: per * p + per]):
                s = sig[nm]
                seen.append(nm)
                assert (s.start, s.byte_order, s.is_signed) == (8 * width * k, "little_endian", True)
                if fd:
                    assert (s.length, s.is_float, s.scale) == (32, True, 1)
                else:
                    lsb = group.lsbs(n)[per * p + k]
                    top = 2 ** (BITS[group.encoding] - 1) - 1
                    assert (s.length, s.is_float, s.scale, s.offset) == (BITS[group.encoding], False, lsb, 0)
                    assert (s.minimum, s.maximum) == (-top * lsb, top * lsb)
                    assert dict(s.choices) == {-top - 1: dbc.OUT_OF_RANGE}
        assert seen == names


def test_database_rejects_bad_arguments():
    for bad in [dict(n_agents=0, order=2), dict(n_agents=codec.MAX_AGENT + 1, order=2),
                dict(n_agents=3, order=0), dict(n_agents=3, order=5)]:
        with pytest.raises(ValueError):
            dbc.database(**bad)
    for lsb in [0.0, -LSB, math.nan]:
        with pytest.raises(ValueError, match="FC_E_CAN_LSB"):
            dbc.database(3, 2, Encoding(Group("int16", lsb), Group()))
    with pytest.raises(ValueError, match="FC_E_CAN_VALUES"):
        dbc.database(3, 4, Encoding(Group(), Group("int24")))
    assert len(dbc.database(codec.MAX_AGENT, 4).messages) == 1 + 2 + 2 * codec.MAX_AGENT


def test_for_scenario_uses_n_agents_order_and_encoding():
    scn = scenario.load("example2")
    assert [message_key(m) for m in dbc.for_scenario(scn).messages] == \
        [message_key(m) for m in dbc.database(scn.n_agents, scn.order, scn.can).messages]
    assert [message_key(m) for m in dbc.for_scenario("example2").messages] == \
        [message_key(m) for m in dbc.for_scenario(scn).messages]
    other = dbc.for_scenario(scn, ENCODINGS["int16"])
    assert {m.is_fd for m in other.messages} == {False}


# ------------------------------------------------------------------ (b), (c) cantools vs the C decoder

_DBS = {}


def _db(order, enc_name):
    """The database as a tool sees it: parsed back from the DBC text."""
    key = (order, enc_name)
    if key not in _DBS:
        _DBS[key] = parse(dbc.dbc_text(codec.MAX_AGENT, order, encoding(enc_name, order)))
    return _DBS[key]


def check_frame(db, cdc, msg):
    """cantools' decoding of msg equals the C decoder's, the reserved code is "OutOfRange" there, and its
    CRC is an independent CRC."""
    ref = cdc.decode(msg)
    m = db.get_message_by_frame_id(msg.arbitration_id)
    got = db.decode_message(msg.arbitration_id, msg.data, decode_choices=False)
    named = db.decode_message(msg.arbitration_id, msg.data, decode_choices=True)
    assert len(msg.data) == m.length and m.is_fd == msg.is_fd
    assert got["Counter"] == ref.counter
    if ref.kind == "sync":
        assert m.name == "SYNC" and got == {"Counter": ref.counter}
        return got
    assert got["CRC"] == crc_independent(msg.arbitration_id, msg.data, msg.is_fd)
    if ref.kind == "reference":
        assert m.name == f"REFERENCE_{ref.part}"
        names = {f"yr_d{ref.first + k}": k for k in range(len(ref.values))}
    else:
        assert m.name == f"STATE_{ref.agent}_{ref.part}"
        names = {f"x{ref.first + k + 1}": k for k in range(len(ref.values))}
    values = {k: v for k, v in got.items() if k not in ("Counter", "CRC")}
    assert set(values) == set(names)
    for sig, v in values.items():
        k = names[sig]
        if ref.invalid >> k & 1:
            if msg.is_fd:
                assert not math.isfinite(v), sig  # the NaN code
            else:
                assert str(named[sig]) == dbc.OUT_OF_RANGE, sig
        else:
            assert v == ref.values[k], sig  # exact: both are raw * lsb in double, or the same float32
    return got


@settings(max_examples=150, deadline=None)
@given(data=st.data(), order=st.integers(1, 4), counter=st.integers(0, 255), agent=st.integers(1, codec.MAX_AGENT),
       enc_name=st.sampled_from(sorted(ENCODINGS)))
def test_cantools_decodes_like_c(data, order, counter, agent, enc_name):
    order = order_for(encoding(enc_name, order), order)
    enc = encoding(enc_name, order)
    cdc, db = Codec(order, enc), _db(order, enc_name)
    lim_r, lim_s = enc.reference.max_abs(order + 1), enc.state.max_abs(order)
    # up to 1.5 x each value's range: some values are out of range, sent and decoded as such
    yr = [data.draw(st.floats(-min(1.5 * m, 3e38), min(1.5 * m, 3e38))) for m in lim_r]
    x = [data.draw(st.floats(-min(1.5 * m, 3e38), min(1.5 * m, 3e38))) for m in lim_s]
    frames = [cdc.sync(counter)] + cdc.reference(yr, counter) + cdc.state(agent, x, counter)
    assert len(frames) == 1 + cdc.reference_parts + cdc.state_parts
    decoded = {}
    for f in frames:
        decoded.update(check_frame(db, cdc, f))
    # every value the project sent is in some signal, within half an lsb (or float32's rounding)
    for names, vals, group in ((["yr_d%d" % j for j in range(order + 1)], yr, enc.reference),
                               (["x%d" % (j + 1) for j in range(order)], x, enc.state)):
        for nm, v, lsb, lim in zip(names, vals, group.lsbs(len(vals)), group.max_abs(len(vals))):
            if group.encoding == "float32":
                assert decoded[nm] == float(np.float32(v))
            elif abs(v) <= lim:
                assert abs(decoded[nm] - v) <= lsb / 2 * (1 + 1e-9)


@pytest.mark.parametrize("enc_name", ["int16", "int24", "int16-per-value"])
@pytest.mark.parametrize("order", [1, 2, 3, 4])
def test_cantools_decodes_extremes_like_c(enc_name, order):
    order = order_for(encoding(enc_name, order), order)
    enc = encoding(enc_name, order)
    cdc, db = Codec(order, enc), _db(order, enc_name)
    for scale in [-1.001, -1.0, -1e-9, 0.0, 1e-9, 1.0, 1.001]:  # +-1.001: beyond the range
        yr = [scale * m for m in enc.reference.max_abs(order + 1)]
        x = [scale * m for m in enc.state.max_abs(order)]
        for f in cdc.reference(yr, 7) + cdc.state(codec.MAX_AGENT, x, 255):
            check_frame(db, cdc, f)
            assert cdc.decode(f).invalid == (0 if abs(scale) <= 1 else 2 ** len(cdc.decode(f).values) - 1)


# ------------------------------------------------------------------ processor-in-the-loop frames

@settings(max_examples=100, deadline=None)
@given(data=st.data(), order=st.integers(1, 4), counter=st.integers(0, 255), agent=st.integers(1, codec.MAX_AGENT))
def test_cantools_decodes_the_pil_sensor_and_actuator_frames_like_c(data, order, counter, agent):
    key = (order, "pil")
    if key not in _DBS:
        _DBS[key] = parse(dbc.dbc_text(codec.MAX_AGENT, order, pil=True))
    db, cdc = _DBS[key], Codec(order)
    fl = st.floats(-3e38, 3e38)
    x = [data.draw(fl) for _ in range(order)]
    qu, u = data.draw(fl), data.draw(fl)
    for msg, name, names, want in ((cdc.sensor(agent, x, counter), f"SENSOR_{agent}",
                                    [f"x{j + 1}" for j in range(order)], x),
                                   (cdc.actuator(agent, qu, u, counter), f"ACTUATOR_{agent}", ["qu", "u"], [qu, u])):
        m = db.get_message_by_frame_id(msg.arbitration_id)
        assert m.name == name and m.is_fd and msg.is_fd and m.length == msg.dlc
        got = db.decode_message(msg.arbitration_id, msg.data)
        ref = cdc.decode_pil(msg)
        assert got["Counter"] == counter == ref.counter and ref.agent == agent
        assert got["CRC"] == crc_independent(msg.arbitration_id, msg.data, True)
        for k, nm in enumerate(names):
            assert got[nm] == ref.values[k] == float(np.float32(want[k]))


def test_pil_frames_are_opt_in_and_outside_the_network_ids():
    plain = dbc.database(3, 2)
    assert not any(m.name.startswith(("SENSOR", "ACTUATOR")) for m in plain.messages)
    db = dbc.database(3, 2, pil=True)
    pil = [m for m in db.messages if m.name.startswith(("SENSOR", "ACTUATOR"))]
    assert sorted(m.frame_id for m in pil) == [0x201, 0x202, 0x203, 0x281, 0x282, 0x283]
    network = {m.frame_id for m in plain.messages}
    assert not network & {m.frame_id for m in pil}
    # the network's codec refuses them, the PIL decoder refuses network frames
    cdc = Codec(2)
    with pytest.raises(codec.FrameError, match="FC_E_CAN_ID"):
        cdc.decode(cdc.sensor(1, [0.1, 0.2], 0))
    with pytest.raises(codec.FrameError, match="FC_E_CAN_ID"):
        cdc.decode_pil(cdc.state(1, [0.1, 0.2], 0)[0])
    bad = cdc.actuator(2, 0.5, 0.4, 1)
    bad.data[3] ^= 1
    with pytest.raises(codec.FrameError, match="FC_E_CAN_CRC"):
        cdc.decode_pil(bad)
    with pytest.raises(ValueError, match="FC_E_NONFINITE_INPUT"):
        cdc.sensor(1, [float("nan"), 0.0], 0)
    with pytest.raises(ValueError, match="FC_E_CAN_AGENT"):
        cdc.actuator(0, 0.0, 0.0, 0)
    with pytest.raises(ValueError, match="2 values"):
        cdc.sensor(1, [0.1], 0)


# ------------------------------------------------------------------ (d) candump log -> cantools decode

@pytest.mark.parametrize("fname, name", [("pyfc_example1.dbc", "example1"), ("pyfc_example2.dbc", "example2")])
def test_cantools_decode_reads_a_candump_log(tmp_path, fname, name):
    scn = scenario.load(name)  # 3 agents; example2: CAN FD frames
    path = SOURCE_DIR / fname
    cdc, db = Codec(scn.order, scn.can), cantools.database.load_file(str(path))
    rng = np.random.default_rng(7)
    frames = []
    for tick in range(5):
        counter = tick & 0xFF
        tick_frames = [cdc.sync(counter)] + cdc.reference(rng.uniform(-4, 4, scn.order + 1), counter)
        for agent in range(1, scn.n_agents + 1):
            tick_frames += cdc.state(agent, rng.uniform(-4, 4, scn.order), counter)
        for k, f in enumerate(tick_frames):
            f.timestamp = 1.0 + tick * scn.dt + k * 1e-4
            f.channel = "vcan0"
        frames += tick_frames
    log = tmp_path / "run.log"
    writer = can.CanutilsLogWriter(str(log), channel="vcan0")
    for f in frames:
        writer.on_message_received(f)
    writer.stop()
    lines = log.read_text().splitlines()
    assert len(lines) == len(frames)
    assert re.match(r"^\(1\.000000\) vcan0 080#00", lines[0])
    assert any("##" in ln for ln in lines) == cdc.fd  # candump's FD notation
    with log.open() as stdin:
        out = subprocess.run([sys.executable, "-m", "cantools", "decode", "--single-line", str(path)],
                             stdin=stdin, capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    decoded = [ln for ln in out.stdout.splitlines() if ln.strip()]
    assert len(decoded) == len(frames)
    seen = set()
    for f, line in zip(frames, decoded):
        want = db.get_message_by_frame_id(f.arbitration_id).name
        match = re.search(r":: (\w+)\((.*)\)$", line)
        assert match, line
        assert match.group(1) == want
        fields = dict(kv.split(": ") for kv in match.group(2).split(", "))
        ref = cdc.decode(f)
        assert int(fields.pop("Counter")) == ref.counter
        if ref.kind != "sync":
            assert int(fields.pop("CRC")) == crc_independent(f.arbitration_id, f.data, f.is_fd)
        for sig, text in fields.items():
            k = int(sig[4:]) - ref.first if sig.startswith("yr_d") else int(sig[1:]) - 1 - ref.first
            assert float(text) == ref.values[k], line
        seen.add(want)
    parts = Codec(scn.order, scn.can)
    assert seen == {m.name for m in db.messages} == (
        {"SYNC"} | {f"REFERENCE_{p}" for p in range(parts.reference_parts)}
        | {f"STATE_{a}_{p}" for a in (1, 2, 3) for p in range(parts.state_parts)})
