"""Authenticated frames (pyfc/can/auth.py, the C core's fc_secoc): the key's sources, the C
AES-CMAC against the `cryptography` package, the codec, the bit-identity of --bus virtual and
--bus codec with authentication on, and the attacks of pyfc/can/attack.py (docs/can.md,
"Authentication")."""
from __future__ import annotations

import dataclasses
import json
import random
from importlib import resources

import can
import numpy as np
import pytest
from cryptography.hazmat.primitives.ciphers import algorithms
from cryptography.hazmat.primitives.cmac import CMAC

from pyfc import scenario
from pyfc._core import ffi, lib
from pyfc.can.attack import Attacker
from pyfc.can.busload import fd_frame_bits
from pyfc.can.auth import ENV, Auth, load_key_file, parse_key, resolve
from pyfc.can.cloop import run_codec
from pyfc.can.codec import Codec, FrameError
from pyfc.can.faults import Faults
from pyfc.can.inprocess import run_virtual
from pyfc.can.link import LinkTable
from pyfc.can.node import LinkConfig
from pyfc.cli import main

FD_LENGTHS = (*range(9), 12, 16, 20, 24, 32, 48, 64)
KEY = bytes.fromhex("2b7e151628aed2a6abf7158809cf4f3c")


@pytest.fixture(scope="module")
def ex1():
    return scenario.load("example1")


# ------------------------------------------------------------------ the key
def test_key_file_tolerates_whitespace_and_rejects_anything_else(tmp_path):
    good = tmp_path / "k"
    good.write_text("  2b7e1516 28aed2a6\nabf71588 09CF4F3C\n\n")
    assert load_key_file(str(good)) == KEY
    for text, why in (("2b7e151628aed2a6abf7158809cf4f3", "31 hex digits"),
                      ("2b7e151628aed2a6abf7158809cf4f3c00", "34 hex digits"),
                      ("0x2b7e151628aed2a6abf7158809cf4f3c", "not a hex digit"),
                      ("2b7e151628aed2a6abf7158809cf4f3g", "not a hex digit"), ("", "0 hex digits")):
        bad = tmp_path / "bad"
        bad.write_text(text)
        with pytest.raises(ValueError) as exc:
            load_key_file(str(bad))
        msg = str(exc.value)
        assert str(bad) in msg and "32 hex digits" in msg and why in msg
        assert text[:12] not in msg or not text  # the file's content is never quoted
    with pytest.raises(ValueError, match="cannot read"):
        load_key_file(str(tmp_path / "missing"))
    (tmp_path / "bin").write_bytes(b"\xff" * 32)
    with pytest.raises(ValueError, match="not ASCII"):
        load_key_file(str(tmp_path / "bin"))


def test_key_from_the_environment_and_the_rules_of_resolve(tmp_path):
    assert resolve(None, None, env={ENV: KEY.hex()}) is None  # the environment alone turns nothing on
    a = resolve(8, None, env={ENV: KEY.hex()})
    assert a.mac_bytes == 8 and a._key == KEY
    with pytest.raises(ValueError, match="--auth-key FILE or set PYFC_AUTH_KEY"):
        resolve(8, None, env={})
    with pytest.raises(ValueError, match=f"environment variable {ENV}"):
        resolve(8, None, env={ENV: "nope"})
    f = tmp_path / "k"
    f.write_text(KEY.hex())
    assert resolve(None, str(f), env={}).mac_bytes == 8  # --auth-key alone: on, the default MAC length
    assert resolve(4, str(f), env={}).mac_bytes == 4
    for bad in (3, 17, 8.0, True):
        with pytest.raises(ValueError, match="mac_bytes .* 4..16"):
            Auth(KEY, bad)
    assert KEY.hex() not in repr(a) and KEY.hex() not in str(a.describe())
    with pytest.raises(TypeError, match="must be text"):
        parse_key(b"00", "x")


# ------------------------------------------------------------------ the MAC
def c_cmac(key: bytes, msg: bytes) -> bytes:
    c = ffi.new("fc_cmac *")
    assert lib.fc_cmac_init(c, key) == lib.FC_OK
    out = ffi.new("uint8_t[16]")
    assert lib.fc_cmac_compute(c, msg if msg else ffi.NULL, len(msg), out) == lib.FC_OK
    return bytes(out)


def test_c_cmac_matches_the_cryptography_package_on_random_inputs():
    rnd = random.Random(12)
    lengths = list(range(0, 70)) + [rnd.randrange(70, 300) for _ in range(50)]
    for n in lengths:
        key, msg = rnd.randbytes(16), rnd.randbytes(n)
        ref = CMAC(algorithms.AES(key))
        ref.update(msg)
        assert c_cmac(key, msg) == ref.finalize(), n


def secured_reference_mac(key: bytes, frame: can.Message, tick: int, mac_bytes: int) -> bytes:
    """The layout of docs/can.md, independently: CMAC(ID BE || data before the MAC || tick BE)."""
    ref = CMAC(algorithms.AES(key))
    ref.update(frame.arbitration_id.to_bytes(2, "big") + bytes(frame.data[:-mac_bytes]) + tick.to_bytes(8, "big"))
    return ref.finalize()[:mac_bytes]


@pytest.mark.parametrize("encoding", ["int16", "int24", "float32"])
@pytest.mark.parametrize("mac_bytes", [4, 8, 16])
def test_codec_secures_every_frame_in_the_documented_layout(ex1, encoding, mac_bytes):
    enc = ex1.can.override(state_encoding=encoding, reference_encoding=encoding)
    plain, sec = Codec(2, enc), Codec(2, enc, auth=Auth(KEY, mac_bytes))
    tick = 70000
    for kind, p_frames, s_frames in (
            ("sync", [plain.sync(tick)], [sec.sync(tick)]),
            ("reference", plain.reference([2.0, 0.5, -0.25], tick), sec.reference([2.0, 0.5, -0.25], tick)),
            ("state", plain.state(3, [1.5, -0.75], tick), sec.state(3, [1.5, -0.75], tick))):
        for p, s in zip(p_frames, s_frames):
            length, fd = sec.wire(kind)
            assert s.is_fd and fd and s.dlc == length == len(s.data)
            assert length == min(L for L in FD_LENGTHS if L >= p.dlc + mac_bytes)
            assert bytes(s.data[:p.dlc]) == bytes(p.data)  # the codec's frame unchanged
            assert not any(s.data[p.dlc:length - mac_bytes])  # zero padding
            assert bytes(s.data[-mac_bytes:]) == secured_reference_mac(KEY, s, tick, mac_bytes)
            d = sec.decode(s, tick)
            assert d.kind == kind and d.tick == tick
    with pytest.raises(TypeError, match="given now"):
        sec.decode(sec.sync(1))
    # the unsecured frame, a wrong key, a replay 256 ticks late
    s = sec.state(3, [1.5, -0.75], tick)[0]
    for bad, now, reason in ((plain.state(3, [1.5, -0.75], tick)[0], tick, "FC_E_CAN_DLC"),
                             (Codec(2, enc, auth=Auth(bytes(16), mac_bytes)).state(3, [1.5, -0.75], tick)[0], tick,
                              "FC_E_AUTH"),
                             (s, tick + 256, "FC_E_AUTH")):
        with pytest.raises(FrameError) as exc:
            sec.decode(bad, now)
        assert exc.value.reason == reason
    assert sec.decode(s, tick + 200).tick == tick  # old but authentic: the link table's business


# ------------------------------------------------------------------ the runs
@pytest.mark.parametrize("case", ["example1", "example2", "order4-ring-int16"])
def test_codec_loop_is_bit_identical_to_the_virtual_bus_with_auth(case):
    """The C loop secures and verifies as the Python path does: with every fault (corruption hits
    MAC bytes too, so FC_E_AUTH counts), the same run and the same frame statistics."""
    from test_can_codec_loop import assert_same_run

    name = "order4-ring" if case.startswith("order4") else case
    sc = scenario.load(name)
    link = LinkConfig(state_encoding="int16", reference_encoding="int16") if "int16" in case else LinkConfig()
    faults = Faults(loss=0.02, duplicate=0.05, corrupt=0.1, delay_ticks=1, silent=[(2, 1.0, 1.3)],
                    restart=[(3, 1.5)], seed=5)
    auth = Auth(KEY, 6 if case == "example2" else 8)
    steps = 300
    rv, sv = run_virtual(sc, steps, sc.dt, link, faults.validate(), auth=auth)
    rc, scod = run_codec(sc, steps, sc.dt, link, faults, auth=auth)
    assert_same_run(rv, rc)
    assert scod == sv
    rx = {k: sum(a["rx"][k] for a in sv["agents"]) for k in sv["agents"][0]["rx"]}
    assert rx["FC_E_AUTH"] > 0 and rx["FC_E_CAN_CRC"] > 0  # flips in the MAC/padding, and in the inner frame
    assert all(m.dlc > 8 for m in Codec(sc.order, link.encoding(sc), auth=auth).state(1, [0.0] * sc.order, 0))


def attacked(sc, steps, auth, kinds, replay_age=10):
    return run_virtual(sc, steps, sc.dt, LinkConfig(), Faults(), auth=auth,
                       attacker=lambda bus: Attacker(bus, sc, sc.can, kinds, auth_like=auth, replay_age=replay_age))


def test_with_auth_every_attack_is_rejected_counted_and_changes_nothing(ex1):
    steps = 400
    auth = Auth(KEY)
    clean, s0 = run_virtual(ex1, steps, ex1.dt, LinkConfig(), Faults(), auth=auth)
    hit, s1 = attacked(ex1, steps, auth, ("forge", "replay", "preempt"))
    for key in ("x", "u", "qu", "theta", "lam"):
        assert np.array_equal(getattr(clean, key), getattr(hit, key)), key
    sent = s1["attacker_sent"]
    assert sent["forge"] == sent["preempt"] == steps and sent["replay"] == steps - 10
    for a0, a1 in zip(s0["agents"], s1["agents"]):
        d = {k: a1["rx"][k] - a0["rx"][k] for k in a0["rx"]}
        dl = {k: a1["links"][k] - a0["links"][k] for k in a0["links"]}
        assert d["frames"] == sum(sent.values())
        assert d["FC_E_AUTH"] == sent["forge"] + sent["preempt"]  # no key: the MAC fails
        # the replays verify (their own old tick) and the link table rejects them
        replays = dl["stale"] if a0["agent"] != 1 else d["own"]
        assert replays == sent["replay"] and dl["accepted"] == 0
        assert dl["replayed"] == (sent["replay"] if a0["agent"] != 1 else 0)  # counted as such
        assert d["FC_E_CAN_CRC"] == d["FC_E_CAN_DLC"] == d["FC_E_CAN_ID"] == 0


def test_without_auth_a_preempting_frame_steers_the_neighbours(ex1):
    """The weakness authentication removes: a frame with the next counter and a valid CRC, sent
    before the genuine one, is used (weight 1, age 0), and the genuine frame is counted stale."""
    codec = Codec(2, ex1.can)
    lt = LinkTable(codec, [1], [1.0], 10, own=2, n_agents=3)
    k = 50
    genuine = codec.state(1, [1.0, 0.1], k)
    forged = codec.state(1, [-7.5, 7.5], k)  # what the attacker sends for tick k, before agent 1
    for m in forged + genuine:
        lt.accept(codec.decode(m), k)
    x, a, age = lt.snapshot(k)
    assert np.array_equal(x[0], [-7.5, 7.5]) and a[0] == 1.0 and age[0] == 0
    assert lt.stats["stale"] == 1
    # the run: the forged state drives agents 2 and 3, and the trajectory is not the clean one
    steps = 200
    clean, _ = run_virtual(ex1, steps, ex1.dt, LinkConfig(), Faults())
    hit, s = attacked(ex1, steps, None, ("preempt",))
    assert not np.allclose(clean.x[:, 1:], hit.x[:, 1:], atol=0.1)
    links = s["agents"][1]["links"]
    assert links["stale"] >= steps - 1  # agent 1's genuine frames lost to the forged ones
    # with auth the same attack is rejected and the run is the clean one
    auth = Auth(KEY)
    clean_a, _ = run_virtual(ex1, steps, ex1.dt, LinkConfig(), Faults(), auth=auth)
    hit_a, sa = attacked(ex1, steps, auth, ("preempt",))
    assert np.array_equal(clean_a.x, hit_a.x)
    assert all(a["rx"]["FC_E_AUTH"] == steps for a in sa["agents"])


# ------------------------------------------------------------------ the scenario and the CLI
def scenario_with(tmp_path, lines: str):
    text = (resources.files("pyfc.scenarios") / "example1.toml").read_text()
    path = tmp_path / "auth.toml"
    path.write_text(text.replace("[can]\n", "[can]\n" + lines + "\n"))
    return path


def test_scenario_auth_table(tmp_path):
    assert scenario.load(str(scenario_with(tmp_path, "auth = true"))).can.auth == 8
    assert scenario.load(str(scenario_with(tmp_path, "auth = false"))).can.auth is None
    assert scenario.load(str(scenario_with(tmp_path, "auth.mac_bytes = 4"))).can.auth == 4
    for lines, what in (("auth.mac_bytes = 20", "can.auth.mac_bytes: must be an integer in 4..16"),
                        ("auth = 3", "can.auth: must be true, false or a table"),
                        ('auth.key = "00"', "the key never goes in a scenario")):
        with pytest.raises(ValueError, match=what):
            scenario.load(str(scenario_with(tmp_path, lines)))


def test_cli_auth_key_turns_auth_on_and_never_prints_the_key(tmp_path, capsys, monkeypatch):
    key = tmp_path / "key.hex"
    key.write_text(KEY.hex() + "\n")
    monkeypatch.delenv(ENV, raising=False)
    assert main(["run", "example1", "--duration", "0.5", "--bus", "codec", "--auth-key", str(key), "--json"]) == 0
    out, err = capsys.readouterr()
    m = json.loads(out)
    assert m["bus"]["auth"] == {"mac": "AES-128-CMAC", "mac_bytes": 8}
    assert KEY.hex() not in out + err and KEY.hex().upper() not in out
    # 5 secured FD frames a tick: SYNC 12 bytes, reference and states 16 (docs/can.md)
    assert m["bus"]["fd"] and m["bus"]["frames_per_s"] == 500
    assert m["bus"]["bits_per_s"] == 100 * (sum(fd_frame_bits(12)) + 4 * sum(fd_frame_bits(16)))
    # a scenario that asks for auth, no key: a clear error
    sc = scenario_with(tmp_path, "auth = true")
    assert main(["run", str(sc), "--duration", "0.1", "--bus", "virtual"]) == 2
    assert "--auth-key FILE or set PYFC_AUTH_KEY" in capsys.readouterr().err
    monkeypatch.setenv(ENV, KEY.hex())
    assert main(["run", str(sc), "--duration", "0.1", "--bus", "virtual", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["bus"]["auth"]["mac_bytes"] == 8
    assert main(["run", "example1", "--duration", "0.1", "--auth-key", str(key)]) == 2  # direct: no frames
    assert "need frames" in capsys.readouterr().err


def test_cli_attack_flag(capsys, tmp_path):
    key = tmp_path / "key.hex"
    key.write_text(KEY.hex())
    assert main(["run", "example1", "--duration", "0.3", "--bus", "virtual", "--auth-key", str(key),
                 "--attack", "forge,replay,preempt", "--json"]) == 0
    m = json.loads(capsys.readouterr().out)
    assert m["bus"]["frames"]["attacker_sent"]["forge"] == 30
    assert all(a["rx"]["FC_E_AUTH"] == 60 for a in m["bus"]["frames"]["agents"])
    assert main(["run", "example1", "--duration", "0.1", "--bus", "codec", "--attack", "forge"]) == 2
