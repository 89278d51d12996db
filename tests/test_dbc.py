"""The DBC description of the protocol (pyfc.can.dbc) against the C codec and tools.

(a) the shipped DBC files are what pyfc.can.dbc generates now (no drift);
(b) cantools decodes every frame the project sends to the C decoder's values;
(c) the CRC signal equals an independent CRC-8 SAE J1850 (crccheck);
(d) ``python -m cantools decode`` reads a candump log written by python-can.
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
from crccheck.crc import Crc8SaeJ1850
from hypothesis import given, settings
from hypothesis import strategies as st

from pyfc import scenario
from pyfc.can import codec, dbc
from pyfc.can.codec import Codec

ROOT = pathlib.Path(__file__).resolve().parents[1]
SOURCE_DIR = ROOT / "pyfc" / "can"
LSB = codec.DEFAULT_LSB
PER = codec.VALUES_PER_FRAME
RAW_MIN, RAW_MAX = -(2**15), 2**15 - 1


def parse(text: str) -> cantools.database.Database:
    return cantools.database.load_string(text, "dbc")


def signal_key(s):
    return (s.name, s.start, s.length, s.byte_order, s.is_signed, s.scale, s.offset, s.minimum, s.maximum)


def message_key(m):
    return (m.frame_id, m.name, m.length, m.is_extended_frame, tuple(m.senders),
            tuple(sorted(signal_key(s) for s in m.signals)))


def crc_independent(frame_id: int, data: bytes) -> int:
    return Crc8SaeJ1850.calc(bytes([frame_id & 0xFF, (frame_id >> 8) & 0x07]) + bytes(data[:7]))


# ------------------------------------------------------------------ (a) shipped files

def test_crccheck_is_the_j1850_crc():
    assert Crc8SaeJ1850.calc(b"123456789") == 0x4B


@pytest.mark.parametrize("fname, name, n_agents, order",
                         [("pyfc_example1.dbc", "example1", 3, 2), ("pyfc_example2.dbc", "example2", 3, 3)])
def test_shipped_dbc_equals_generated(fname, name, n_agents, order):
    assert dbc.SHIPPED[fname] == name
    scn = scenario.load(name)
    assert (scn.n_agents, scn.order) == (n_agents, order)
    path = SOURCE_DIR / fname
    shipped_text = path.read_bytes().decode()
    generated = dbc.for_scenario(scn)
    regen = f"regenerate: python -m pyfc.can.dbc {name} -o pyfc/can/{fname}"
    # the text, line endings aside (git may normalise them)
    assert shipped_text.splitlines() == generated.as_dbc_string().splitlines(), regen
    assert generated.as_dbc_string() == dbc.dbc_text(n_agents, order, LSB, LSB)
    # and the parsed databases, message by message
    shipped, gen = cantools.database.load_file(str(path)), parse(generated.as_dbc_string())
    assert [message_key(m) for m in shipped.messages] == [message_key(m) for m in gen.messages], regen
    assert [message_key(m) for m in shipped.messages] == [message_key(m) for m in generated.messages], regen
    assert [n.name for n in shipped.nodes] == ["MASTER"] + [f"AGENT_{a}" for a in range(1, n_agents + 1)]


@pytest.mark.parametrize("fname", sorted(dbc.SHIPPED))
def test_shipped_dbc_is_installed(fname):
    """The wheel carries the DBC files (pyproject package-data "pyfc.can" = ["*.dbc"])."""
    res = resources.files("pyfc.can") / fname
    assert res.is_file(), f"{fname} is not in the installed pyfc.can package (package-data missing?)"
    assert res.read_bytes().decode().splitlines() == (SOURCE_DIR / fname).read_bytes().decode().splitlines()


@pytest.mark.parametrize("order", [1, 2, 3, 4])
def test_database_layout(order):
    db = dbc.database(4, order, LSB, 2 * LSB)
    ids = [m.frame_id for m in db.messages]
    ref_parts, state_parts = codec.parts(order + 1), codec.parts(order)
    assert ids == ([codec.SYNC_ID] + [codec.REFERENCE_ID + p for p in range(ref_parts)]
                   + [codec.STATE_ID + codec.PART_STRIDE * p + a for a in range(1, 5) for p in range(state_parts)])
    sync = db.get_message_by_name("SYNC")
    assert (sync.length, [signal_key(s) for s in sync.signals]) == (
        1, [("Counter", 0, 8, "little_endian", False, 1, 0, 0, 255)])
    ref_names = [s.name for p in range(ref_parts) for s in db.get_message_by_name(f"REFERENCE_{p}").signals
                 if s.name.startswith("yr_d")]
    assert sorted(ref_names) == sorted(f"yr_d{j}" for j in range(order + 1))
    for p in range(ref_parts):
        m = db.get_message_by_name(f"REFERENCE_{p}")
        for s in m.signals:
            if s.name.startswith("yr_d"):
                k = int(s.name[4:]) - PER * p
                assert (s.start, s.length, s.byte_order, s.is_signed, s.scale, s.offset) == (
                    16 * k, 16, "little_endian", True, 2 * LSB, 0)
                assert (s.minimum, s.maximum) == (RAW_MIN * 2 * LSB, RAW_MAX * 2 * LSB)
    for a in range(1, 5):
        names = []
        for p in range(state_parts):
            m = db.get_message_by_name(f"STATE_{a}_{p}")
            assert m.length == 8 and m.senders == [f"AGENT_{a}"]
            sig = {s.name: s for s in m.signals}
            assert (sig["Counter"].start, sig["Counter"].length, sig["CRC"].start, sig["CRC"].length) == (48, 8, 56, 8)
            assert "SAE J1850" in sig["CRC"].comment and "SAE J1850" in m.comment
            for s in m.signals:
                if s.name.startswith("x"):
                    names.append(s.name)
                    assert s.start == 16 * (int(s.name[1:]) - 1 - PER * p) and s.scale == LSB and s.is_signed
        assert sorted(names) == sorted(f"x{j}" for j in range(1, order + 1))


def test_database_rejects_bad_arguments():
    for bad in [dict(n_agents=0, order=2), dict(n_agents=codec.MAX_AGENT + 1, order=2),
                dict(n_agents=3, order=0), dict(n_agents=3, order=6)]:
        with pytest.raises(ValueError):
            dbc.database(state_lsb=LSB, reference_lsb=LSB, **bad)
    for lsb in [0.0, -LSB, math.nan]:
        with pytest.raises(ValueError, match="FC_E_CAN_LSB"):
            dbc.database(3, 2, lsb, LSB)
    assert len(dbc.database(codec.MAX_AGENT, 4).messages) == 1 + 2 + 2 * codec.MAX_AGENT


def test_for_scenario_uses_n_agents_and_order():
    scn = scenario.load("example2")
    assert [message_key(m) for m in dbc.for_scenario(scn).messages] == \
        [message_key(m) for m in dbc.database(scn.n_agents, scn.order, LSB, LSB).messages]
    assert [message_key(m) for m in dbc.for_scenario("example2").messages] == \
        [message_key(m) for m in dbc.for_scenario(scn).messages]


# ------------------------------------------------------------------ (b), (c) cantools vs the C decoder

_DBS = {}


def _db(order, state_lsb, reference_lsb):
    """The database as a tool sees it: parsed back from the DBC text."""
    key = (order, state_lsb, reference_lsb)
    if key not in _DBS:
        _DBS[key] = parse(dbc.dbc_text(codec.MAX_AGENT, order, state_lsb, reference_lsb))
    return _DBS[key]


def check_frame(db, cdc, msg):
    """cantools' decoding of msg equals the C decoder's, and its CRC an independent CRC."""
    ref = cdc.decode(msg)
    m = db.get_message_by_frame_id(msg.arbitration_id)
    got = db.decode_message(msg.arbitration_id, msg.data, decode_choices=False)
    assert len(msg.data) == m.length
    assert got["Counter"] == ref.counter
    if ref.kind == "sync":
        assert m.name == "SYNC" and got == {"Counter": ref.counter}
        return got
    assert got["CRC"] == crc_independent(msg.arbitration_id, msg.data) == msg.data[7]
    if ref.kind == "reference":
        assert m.name == f"REFERENCE_{ref.part}"
        names = {f"yr_d{PER * ref.part + k}": k for k in range(PER)}
    else:
        assert m.name == f"STATE_{ref.agent}_{ref.part}"
        names = {f"x{PER * ref.part + k + 1}": k for k in range(PER)}
    values = {k: v for k, v in got.items() if k not in ("Counter", "CRC")}
    assert values, "a value frame without value signals"
    for sig, v in values.items():
        assert v == ref.values[names[sig]], sig  # exact: both are int16 * lsb in double
    return got


@settings(max_examples=150, deadline=None)
@given(data=st.data(), order=st.integers(1, 4), counter=st.integers(0, 255),
       agent=st.integers(1, codec.MAX_AGENT),
       lsbs=st.sampled_from([(LSB, LSB), (2.0**-8, 2.0**-10), (1e-3, 0.01)]))
def test_cantools_decodes_like_c(data, order, counter, agent, lsbs):
    state_lsb, reference_lsb = lsbs
    cdc, db = Codec(state_lsb, reference_lsb), _db(order, state_lsb, reference_lsb)
    yr = data.draw(st.lists(st.floats(RAW_MIN * reference_lsb, RAW_MAX * reference_lsb), min_size=order + 1,
                            max_size=order + 1))
    x = data.draw(st.lists(st.floats(RAW_MIN * state_lsb, RAW_MAX * state_lsb), min_size=order, max_size=order))
    frames = [cdc.sync(counter)] + cdc.reference(yr, counter) + cdc.state(agent, x, counter)
    assert len(frames) == 1 + codec.parts(order + 1) + codec.parts(order)
    decoded = {}
    for f in frames:
        decoded.update(check_frame(db, cdc, f))
    # every value the project sent is in some signal, decoded to round(v / lsb) * lsb
    for j, v in enumerate(yr):
        assert abs(decoded[f"yr_d{j}"] - v) <= reference_lsb / 2 * (1 + 1e-9)
    for j, v in enumerate(x):
        assert abs(decoded[f"x{j + 1}"] - v) <= state_lsb / 2 * (1 + 1e-9)


@pytest.mark.parametrize("order", [1, 2, 3, 4])
def test_cantools_decodes_extremes_like_c(order):
    cdc, db = Codec(), _db(order, LSB, LSB)
    for raw in [RAW_MIN, -1, 0, 1, RAW_MAX]:
        v = raw * LSB
        for f in cdc.reference([v] * (order + 1), raw & 0xFF) + cdc.state(codec.MAX_AGENT, [v] * order, 255):
            got = check_frame(db, cdc, f)
            assert all(val == v for k, val in got.items() if k not in ("Counter", "CRC"))


# ------------------------------------------------------------------ (d) candump log -> cantools decode

def test_cantools_decode_reads_a_candump_log(tmp_path):
    scn = scenario.load("example2")  # 3 agents, n = 3: two reference frames, one state frame each
    path = SOURCE_DIR / "pyfc_example2.dbc"
    cdc, db = Codec(), cantools.database.load_file(str(path))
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
            assert int(fields.pop("CRC")) == crc_independent(f.arbitration_id, f.data)
        offset = PER * ref.part
        for sig, text in fields.items():
            k = int(sig[4:]) - offset if sig.startswith("yr_d") else int(sig[1:]) - 1 - offset
            assert float(text) == ref.values[k], line
        seen.add(want)
    assert seen == {m.name for m in db.messages} == {"SYNC", "REFERENCE_0", "REFERENCE_1",
                                                     "STATE_1_0", "STATE_2_0", "STATE_3_0"}
