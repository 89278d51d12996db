"""Issue 11, item 2: every bad input to the scenario loader, the CLI and the API, answered with one
line naming the file, the key or the flag, and what is allowed; never a traceback, a hang or a
silent coercion. One test per case the issue lists."""
import copy
import dataclasses
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
import tomllib
from importlib import resources

import numpy as np
import pytest

from pyfc.agent import Agent
from pyfc.cli import main
from pyfc.record import RunTooLarge, check_memory, record_bytes
from pyfc.scenario import ScenarioError, load
from pyfc.sim import simulate

EXAMPLE1 = (resources.files("pyfc.scenarios") / "example1.toml").read_text()


def _file(tmp_path, old=None, new=None, text=None, name="s.toml"):
    path = tmp_path / name
    if text is None:
        assert old in EXAMPLE1, old
        text = EXAMPLE1.replace(old, new, 1)
    path.write_text(text)
    return str(path)


def _load_error(path) -> str:
    with pytest.raises(ScenarioError) as info:
        load(path)
    text = str(info.value)
    assert "\n" not in text
    return text


def _cli(capsys, *argv) -> tuple[int, str, str]:
    """rc, stdout, the one stderr line (an error must be exactly one line)."""
    try:
        rc = main(list(argv))
    except SystemExit as exc:  # argparse's refusals: one line naming the flag
        rc = exc.code
    out, err = capsys.readouterr()
    assert "Traceback" not in err
    if rc == 2:
        lines = err.strip().splitlines()
        assert len(lines) == 1, err
        return rc, out, lines[0]
    return rc, out, err


# ------------------------------------------------------------------ the scenario file

@pytest.mark.parametrize("old, new, key, what", [
    ("c = [[0.15, 0.05], [0.35, 0.01], [0.35, 0.01]]", 'c = ["0.15", "0.05"]', "controller.c", "a string"),
    ("adjacency = [[0, 1, 1]", 'adjacency = [[0, "1", 1]', "graph.adjacency", "a string"),
    ("m = [0.5, 0.25, 0.25]", "m = [true, 0.25, 0.25]", "controller.m", "a boolean"),
    ("pinning = [1, 0, 0]", "pinning = [true, false, false]", "graph.pinning", "a boolean"),
    ("initial_state = [[0.6, 0.45]", 'initial_state = [["0.6", 0.45]', "plant.initial_state", "a string"),
    ("centres = [2.0, 1.0", "centres = [true, 1.0", "controller.fuzzy.centres", "a boolean"),
    ("steps = [2]", "steps = [true]", "controller.fuzzy.steps", "must list steps"),
])
def test_array_values_are_numbers_not_strings_or_bools(tmp_path, old, new, key, what):
    path = _file(tmp_path, old, new)
    text = _load_error(path)
    assert text.startswith(f"{path}: {key}: "), text
    assert what in text


def test_a_misspelt_table_is_named(tmp_path):
    path = _file(tmp_path, "[simulation]", "[simulaton]")
    assert _load_error(path) == f"{path}: simulaton: unknown table (did you mean simulation?)"


def test_a_misspelt_key_gets_the_near_miss(tmp_path):
    path = _file(tmp_path, "kappa = 0.01", "kapa = 0.01")
    assert _load_error(path) == f"{path}: controller.kapa: unknown key (did you mean kappa?)"


def test_a_file_that_is_not_utf8_is_named(tmp_path):
    path = tmp_path / "latin1.toml"
    path.write_bytes(EXAMPLE1.replace("Example 1", "Exemple \xe9", 1).encode("latin-1"))
    text = _load_error(str(path))
    assert text.startswith(f"{path}: not UTF-8 text (byte 0xe9 on line 1)"), text


def test_a_directory_is_said_to_be_one(tmp_path):
    d = tmp_path / "scen.toml"
    d.mkdir()
    assert _load_error(str(d)).startswith(f"{d}: is a directory, not a scenario file")


def test_an_unreadable_file_is_named(tmp_path):
    if os.geteuid() == 0:
        pytest.skip("root reads any file")
    path = _file(tmp_path, "kappa", "kappa")
    os.chmod(path, 0)
    assert _load_error(path).startswith(f"{path}: cannot read: Permission denied")


@pytest.mark.parametrize("d, pattern", [
    ("9**9**9", r"exponent of \*\* must be an integer literal in -16\.\.16"),
    ("(x1**16)**16**16", r"exponent of \*\*"),
    ("'abc'", r"unsupported constant 'abc'"),
    ("1e999", r"not finite"),
    ("9" * 5000, r"invalid expression"),
    ("x1+" * 1000 + "1", r"invalid expression .*characters long, at most 2048"),
])
def test_plant_expressions_cost_what_they_say(tmp_path, d, pattern):
    text = EXAMPLE1.replace('model = "example1"', f'model = "strict-feedback"\nf = ["0", "0"]\nd = ["0", "{d}"]')
    text = re.sub(r"\ndisturbance_\w+ = .*", "", text)
    path = _file(tmp_path, text=text)
    start = time.monotonic()
    msg = _load_error(path)
    assert time.monotonic() - start < 2.0  # bounded: no big-integer arithmetic, no folding
    assert msg.startswith(f"{path}: plant.d[1]: "), msg
    assert re.search(pattern, msg), msg


def test_delta_near_1_names_delta_not_n_levels(tmp_path):
    path = _file(tmp_path, "delta = 0.1 ", "delta = 0.999999 ")
    msg = _load_error(path)
    assert msg.startswith(f"{path}: quantizer.delta: the top level of 96 levels overflows a double"), msg
    assert "n_levels" not in msg
    allowed = float(re.search(r"allowed delta in \(0, ([0-9.e-]+)\]", msg).group(1))
    from pyfc.quantizer import Quantizer
    assert np.isfinite(Quantizer("log", 0.01, delta=allowed).u_max)  # the bound: a code book that exists
    with pytest.raises(ValueError, match="FC_E_QUANT_OVERFLOW"):
        Quantizer("log", 0.01, delta=min(allowed * 1.001, 0.9999999))


@pytest.mark.parametrize("old, new, key, fix", [
    ("delta = 0.1 ", "delta = 1e-9 ", "quantizer.delta", r"allowed delta >= ([0-9.e-]+)"),
    ("u_min = 0.01", "u_min = 1e-300", "quantizer.u_min", r"allowed u_min >= ([0-9.e-]+)"),
])
def test_a_code_book_that_cannot_hold_the_first_control_is_refused_at_load(tmp_path, old, new, key, fix):
    # these loaded, then stopped at t = 0 with FC_E_QUANT_RANGE, as if the run had diverged
    path = _file(tmp_path, old, new)
    msg = _load_error(path)
    assert msg.startswith(f"{path}: {key}: agent 1 sends |u| = "), msg
    assert "above the top level u_max" in msg
    assert re.search(fix, msg), msg


def test_u_min_below_twice_the_smallest_normal_names_the_key(tmp_path):
    path = _file(tmp_path, "u_min = 0.01", "u_min = 1e-310")
    assert _load_error(path).startswith(f"{path}: quantizer.u_min: must be >= 2 x the smallest normal double")


# ------------------------------------------------------------------ the command line

@pytest.mark.parametrize("argv, pattern", [
    (["--silent", "0:1:2"], r"^pyfc: error: --silent: agent must be in 1\.\.3, the scenario's agents \(got 0"),
    (["--silent", "9:1:2"], r"^pyfc: error: --silent: agent must be in 1\.\.3.*got 9"),
    (["--restart", "7:2"], r"^pyfc: error: --restart: agent must be in 1\.\.3.*got 7"),
    (["--silent", "1:5:7"], r"--silent: the window must start before the run ends at t = 3 s"),
    (["--restart", "1:3"], r"--restart: AT must lie before the run ends"),
    (["--silent", "1:2:1"], r"argument --silent: the window AGENT:FROM:TO needs FROM < TO"),
    (["--silent", "1:nan:2"], r"argument --silent: times must be finite seconds >= 0"),
    (["--event-threshold", "-1"], r"argument --event-threshold: must be a finite number >= 0, got -1"),
    (["--event-threshold", "nan"], r"argument --event-threshold: must be a finite number >= 0, got nan"),
    (["--delay", "-1"], r"argument --delay: must be an integer in 0\.\.100"),
    (["--seed", "-1"], r"argument --seed: must be an integer in 0\.\."),
    (["--state-lsb", "3"], r"--state-lsb: with int24 .* the lsb must lie in \[2\.38e-07, 2\].*\(got 3\)"),
    (["--state-lsb", "1e-9"], r"--state-lsb: with int24 .*\(got 1e-09\)"),
    (["--state-encoding", "int16", "--state-lsb", "1e-5"], r"--state-lsb: with int16 .*lie in \[6\.1e-05, 2\]"),
    (["--state-encoding", "float32", "--state-lsb", "0.1"], r"--state-lsb: a float32 group has no lsb"),
    (["--reference-lsb", "100"], r"--reference-lsb: with int16 .*\(got 100\)"),
])
def test_bus_flags_are_checked_against_the_scenario(capsys, monkeypatch, argv, pattern):
    import pyfc.can.cloop
    monkeypatch.setattr(pyfc.can.cloop, "run_codec", lambda *a, **k: pytest.fail("the run started"))
    rc, out, line = _cli(capsys, "run", "example1", "--bus", "codec", "--duration", "3", *argv)
    assert rc == 2 and out == ""
    assert re.search(pattern, line), line


def test_an_lsb_in_range_runs(capsys):
    assert main(["run", "example1", "--bus", "codec", "--duration", "0.5", "--state-lsb", "0.5", "--json"]) == 0
    json.loads(capsys.readouterr().out)


@pytest.mark.parametrize("argv, what", [
    (["--dt", "1e-6"], "--dt 1e-06"),
    (["--duration", "1e7"], "--duration 1e+07"),
])
def test_a_run_that_cannot_fit_is_refused_before_allocating(capsys, argv, what):
    rc, out, line = _cli(capsys, "run", "example1", *argv)
    assert rc == 2 and out == ""
    assert line.startswith(f"pyfc: error: {what}: the record of "), line
    assert re.search(r"needs about [0-9.]+ [GT]iB, more than the .* available", line)
    assert re.search(r"--record-every \d+ or more fits", line) and "--duration" in line


@pytest.mark.parametrize("old, new", [("dt = 0.01   ", "dt = 1e-9   "), ("duration = 500.0", "duration = 1e9")])
def test_a_scenario_horizon_that_cannot_fit_names_the_file(capsys, tmp_path, old, new):
    path = _file(tmp_path, old, new)
    rc, out, line = _cli(capsys, "run", path)
    assert rc == 2
    assert line.startswith(f"pyfc: error: {path}: simulation.duration / simulation.dt: the record of "), line
    assert "TiB" in line


def test_the_memory_estimate_matches_what_a_recorder_allocates():
    from pyfc.record import Recorder
    steps, N, n = 20_000, 3, 2
    rec = Recorder(scenario="s", quantizer="log", dt=0.01, steps=steps, x0=np.zeros((N, n)), yr_of=lambda t: 0 * t,
                   lam0=np.zeros((N, n)), theta0=np.zeros((N, n, 5)), rules=np.array([[0, 5]] * N))
    got = sum(a.nbytes for a in (rec.X, rec.YR, rec.LAM, rec.TH, rec.U, rec.QU))
    est = record_bytes(steps, N, n, 1, 5, 1)
    assert got <= est <= 1.5 * got + 8 * 4096 * 60
    with pytest.raises(RunTooLarge, match=r"--record-every \d+ or more fits"):
        check_memory(steps, N, n, 1, 5, 1, available=got // 2)
    with pytest.raises(RunTooLarge):  # the API too, before numpy allocates anything
        simulate(load("example1"), duration=1e9)


def test_a_period_that_breaks_the_gain_bound_names_the_flag(capsys):
    rc, _, line = _cli(capsys, "run", "example1", "--dt", "1e30", "--duration", "1e31")
    assert rc == 2
    assert re.search(r"--dt: agent 1's sampled-loop gain bound cannot be met at dt = 1e\+30 s .*allowed dt <= 0\.2",
                     line), line


def test_bad_out_paths_fail_before_the_run_with_the_flag(capsys, tmp_path, monkeypatch):
    import pyfc.cli as cli
    monkeypatch.setattr(cli, "simulate", lambda *a, **k: pytest.fail("the run started"))
    rc, _, line = _cli(capsys, "run", "example1", "--out", str(tmp_path / "no" / "f.npz"))
    assert rc == 2 and line.startswith(f"pyfc: error: --out: cannot write '{tmp_path}/no/f.npz': No such file")
    rc, _, line = _cli(capsys, "run", "example1", "--out", str(tmp_path))
    assert rc == 2 and "--out: " in line and "is a folder" in line
    if os.geteuid() != 0:
        ro = tmp_path / "ro"
        ro.mkdir(mode=0o500)
        rc, _, line = _cli(capsys, "run", "example1", "--out", str(ro / "f.npz"))
        assert rc == 2 and "Permission denied" in line


def test_out_without_npz_says_where_it_wrote(capsys, tmp_path):
    rc = main(["run", "example1", "--duration", "0.1", "--out", str(tmp_path / "outdir")])
    err = capsys.readouterr().err
    assert rc == 0 and (tmp_path / "outdir.npz").is_file()
    assert err.strip() == f"pyfc: wrote {tmp_path}/outdir.npz (--out {tmp_path}/outdir: the .npz suffix added)"


def test_bad_plot_paths_fail_before_the_run(capsys, tmp_path, monkeypatch):
    import pyfc.cli as cli
    monkeypatch.setattr(cli, "simulate", lambda *a, **k: pytest.fail("the run started"))
    f = tmp_path / "a-file"
    f.write_text("x")
    for command in ("run", "compare"):
        rc, out, line = _cli(capsys, command, "example1", "--plot", str(f))
        assert rc == 2 and out == ""
        assert line == f"pyfc: error: --plot: '{f}' exists and is not a folder (figures are written into a folder)"
    rc, _, line = _cli(capsys, "run", "example1", "--plot", str(f / "sub"))
    assert rc == 2 and "--plot: cannot make the folder" in line


def test_compare_json_exits_as_text_mode_does_with_the_reason(capsys):
    rc_text = main(["compare", "example2-as-printed"])
    text = capsys.readouterr().out
    rc_json = main(["compare", "example2-as-printed", "--json"])
    out = capsys.readouterr().out
    assert rc_text == rc_json == 3
    d = json.loads(out, parse_constant=_no_constant)
    for q, run in d["runs"].items():
        assert run["bounded"] is False and run["failure"].startswith("t = "), q
        assert f"stopped early: {run['failure']}" in text


def _no_constant(name):
    raise AssertionError(f"{name} is not JSON")


def test_run_json_has_no_infinity_or_nan(capsys):
    # the literal design of example2 as printed: the run stops early, its metrics have non-finite values
    rc = main(["run", "example2-as-printed", "--json", "--duration", "30"])
    out = capsys.readouterr().out
    assert rc == 3
    assert not re.search(r"\b(Infinity|NaN)\b", out)
    m = json.loads(out, parse_constant=_no_constant)
    assert m["failure"] and m["bounded"] is False
    from pyfc.cli import _dumps
    assert _dumps({"a": float("inf"), "b": [float("nan"), 1.0]}) == '{"a": null, "b": [null, 1.0]}'


def test_sigint_mid_run_is_one_line_and_130():
    exe = shutil.which("pyfc") or pytest.skip("no pyfc console script on PATH")
    proc = subprocess.Popen([exe, "run", "example1", "--duration", "1e6", "--record-every", "1000"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(2.0)  # past the imports and the load: inside the run
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "Traceback" not in err and err.strip() == "pyfc: interrupted"


# ------------------------------------------------------------------ the Python API

GOOD = dict(x=[0.6, 0.45], x_nb=[[0.65, 0.6], [0.75, 0.6]], a_nb=[1.0, 1.0])


def test_complex_arrays_are_refused_not_truncated():
    sc = load("example1")
    a = Agent(sc.configs[0], 2)
    with pytest.raises(TypeError, match=r"x must be an array of real numbers, got a complex number"):
        a.step(**{**GOOD, "x": [0.6 + 1j, 0.45]}, mu=1.0, yr=[2.0, 0.0, 0.0])
    with pytest.raises(TypeError, match=r"x0 must be an array of real numbers"):
        simulate(dataclasses.replace(sc, x0=sc.x0 + 1j), duration=0.1)
    with pytest.raises(TypeError, match=r"c must be an array of real numbers"):
        Agent(dataclasses.replace(sc.configs[0], c=np.array([0.15 + 1j, 0.05])), 2)
    with pytest.raises(TypeError, match=r"a boolean"):
        Agent(dataclasses.replace(sc.configs[0], c=[True, 0.05]), 2)


def test_dt_must_be_finite_and_meet_the_gain_bound():
    sc = load("example1")
    a = Agent(sc.configs[0], 2)
    for dt in (float("inf"), float("nan"), 0.0, -1.0):
        with pytest.raises(ValueError, match=r"dt must be a finite number > 0"):
            a.step(**GOOD, mu=1.0, yr=[2.0, 0.0, 0.0], dt=dt)
    with pytest.raises(ValueError, match=r"dt: agent 1's sampled-loop gain bound cannot be met at dt = 1e\+30"):
        simulate(sc, duration=1e31, dt=1e30)
    with pytest.raises(ValueError, match=r"dt must be a finite number > 0"):
        simulate(sc, dt=float("inf"))
    with pytest.raises(ValueError, match=r"more ticks than can be counted"):
        simulate(sc, duration=1e300, dt=1e-300)


def test_a_pinned_agent_needs_yr():
    sc = load("example1")
    a = Agent(sc.configs[0], 2)
    with pytest.raises(ValueError, match=r"yr is required for a pinned agent \(mu = 1 > 0\)"):
        a.step(**GOOD, mu=1.0)
    with pytest.raises(ValueError, match=r"yr is required"):
        a.eval(**GOOD, mu=0.5)
    a.step(**GOOD, mu=0.0)  # not pinned: the reference does not enter, none is needed
    before = a.lam
    with pytest.raises(ValueError):
        a.step(**GOOD, mu=1.0)
    np.testing.assert_array_equal(a.lam, before)  # refused before the C step


@pytest.mark.parametrize("key", ["gamma", "chi", "eta", "eps_bar", "lambda0"])
def test_a_per_step_key_left_out_takes_its_default(tmp_path, key):
    # found by the fuzzer: the default came back as a float and crashed with AttributeError
    text = re.sub(rf"\n{key} = .*", "", EXAMPLE1)
    sc = load(_file(tmp_path, text=text))
    default = {"gamma": 1.0, "chi": 0.01, "eta": 1.0, "eps_bar": 0.01, "lambda0": 0.0}[key]
    np.testing.assert_array_equal(getattr(sc.configs[0], key), [default, default])
