"""The ``pyfc`` command line: run, compare, scenarios; errors as one clean line."""
import json
import re
import shutil
import subprocess

import numpy as np
import pytest

from pyfc.cli import main
from pyfc.scenario import load, shipped

TOP_KEYS = {"scenario", "quantizer", "dt", "steps", "agents", "total_jumps", "bounded",
            "bus",  # the bus model's load (issue 4): frames/s, bits/s, load %
            "steady_jumps_per_s", "tail_window_s", "drift_window_s",  # issue 10: steady state, drift
            "real"}  # the controllers' arithmetic, --real
AGENT_KEYS = {"id", "final_abs_error", "tail_max_abs_error", "jumps", "max_abs_u",
              "steady_jumps_per_s", "drift_per_1e4_s"}


def run_json(capsys, *argv):
    rc = main(["run", *argv, "--json"])
    out, err = capsys.readouterr()
    assert err == ""
    lines = out.strip().splitlines()
    assert len(lines) == 1, out
    return rc, json.loads(lines[0])


def check_schema(m, steps, n_agents=3, bus=True):
    assert set(m) == (TOP_KEYS if bus else TOP_KEYS - {"bus"})
    assert m["steps"] == steps and type(m["steps"]) is int
    assert isinstance(m["bounded"], bool)
    assert len(m["agents"]) == n_agents
    for i, a in enumerate(m["agents"]):
        assert set(a) == AGENT_KEYS
        assert a["id"] == i + 1
        assert type(a["jumps"]) is int and 0 <= a["jumps"] <= steps - 1
        for k in ("final_abs_error", "tail_max_abs_error", "max_abs_u"):
            assert isinstance(a[k], float) and np.isfinite(a[k]) and a[k] >= 0
        assert a["tail_max_abs_error"] >= a["final_abs_error"]
    assert type(m["total_jumps"]) is int
    assert m["total_jumps"] == sum(a["jumps"] for a in m["agents"])


def test_run_json_schema(capsys):
    rc, m = run_json(capsys, "example1", "--duration", "5")
    assert rc == 0
    check_schema(m, 500)
    assert m["scenario"] == "example1" and m["quantizer"] == "hysteresis" and m["dt"] == 0.01
    assert m["real"] == "float64"
    assert m["bounded"] is True
    assert m["total_jumps"] > 0


def test_run_quantizer_override(capsys):
    _, hyst = run_json(capsys, "example1", "--duration", "5")
    _, log = run_json(capsys, "example1", "--duration", "5", "--quantizer", "log")
    _, none = run_json(capsys, "example1", "--duration", "5", "--quantizer", "none")
    assert (hyst["quantizer"], log["quantizer"], none["quantizer"]) == ("hysteresis", "log", "none")
    check_schema(log, 500)
    # unquantized, the transmitted control changes at (nearly) every step; quantized, far less often
    assert all(a["jumps"] >= 490 for a in none["agents"])
    assert hyst["total_jumps"] < none["total_jumps"] and log["total_jumps"] < none["total_jumps"]
    assert log["total_jumps"] != hyst["total_jumps"]


def test_run_dt_override(capsys):
    _, m = run_json(capsys, "example1", "--duration", "2", "--dt", "0.02")
    assert m["dt"] == 0.02 and m["steps"] == 100


def test_run_writes_npz(tmp_path, capsys):
    out = tmp_path / "f.npz"
    rc = main(["run", "example1", "--duration", "5", "--out", str(out), "--json"])
    m = json.loads(capsys.readouterr().out)
    assert rc == 0 and out.is_file()
    steps, N, n = 500, 3, 2
    with np.load(out) as f:
        assert {"t", "x", "u", "qu", "theta", "lam"} <= set(f.files)
        assert f["t"].shape == (steps + 1,)
        assert f["x"].shape == (steps + 1, N, n)
        assert f["u"].shape == (steps, N)
        assert f["qu"].shape == (steps, N)
        assert f["theta"].shape == (steps + 1, N, n, 5)  # 5 rules at step 2
        assert f["lam"].shape == (steps + 1, N, n)
        np.testing.assert_allclose(f["t"][[0, -1]], [0.0, 5.0])
        np.testing.assert_array_equal(f["x"][0], load("example1").x0)
        np.testing.assert_array_equal(f["lam"][0], [[0.0, 0.2], [0.0, 0.2], [0.2, 0.2]])
        np.testing.assert_array_equal(f["theta"][0, :, 1], np.full((3, 5), 0.2))
        # the file and the printed metrics describe the same run
        err = np.abs(f["x"][-1, :, 0] - 2.0)
        np.testing.assert_allclose(err, [a["final_abs_error"] for a in m["agents"]], rtol=1e-12)
        np.testing.assert_allclose(np.abs(f["u"]).max(axis=0), [a["max_abs_u"] for a in m["agents"]])
        jumps = np.count_nonzero(np.abs(np.diff(f["qu"], axis=0)) > 1e-6, axis=0)
        assert list(jumps) == [a["jumps"] for a in m["agents"]]


AGENT_ROW = re.compile(r"^\s*(\d+)\s+\d\.\d{4}e[+-]\d+\s+\d\.\d{4}e[+-]\d+\s+(\d+)\s+\S+\s*$")


@pytest.mark.parametrize("name, n_agents", [("example1", 3), ("order4-ring", 6)])
def test_run_table_has_one_row_per_agent(capsys, name, n_agents):
    rc = main(["run", name, "--duration", "0.5"])
    out = capsys.readouterr().out
    assert rc == 0
    lines = out.splitlines()
    assert lines[0].startswith(f"scenario {name}") and "bounded yes" in lines[0]
    rows = [AGENT_ROW.match(line) for line in lines]
    ids = [int(r.group(1)) for r in rows if r]
    assert ids == list(range(1, n_agents + 1)), out
    total = [line for line in lines if line.split()[:1] == ["total"]]
    assert len(total) == 1
    assert int(total[0].split()[-1]) == sum(int(r.group(2)) for r in rows if r)


def test_scenarios_lists_shipped(capsys):
    assert main(["scenarios"]) == 0
    out = capsys.readouterr().out
    listed = [line.split()[0] for line in out.splitlines() if line.strip()]
    assert listed == shipped()
    assert "example1" in listed and "example2" in listed
    assert re.search(r"^example1\s+n=2 N=3\b", out, re.M)
    assert re.search(r"^example2\s+n=3 N=3\b", out, re.M)


@pytest.fixture
def bad_scenario(tmp_path):
    from importlib import resources
    text = (resources.files("pyfc.scenarios") / "example1.toml").read_text()
    path = tmp_path / "bad.toml"
    path.write_text(text.replace("[controller]\n", "[controller]\ngain = 2.0\n"))
    return path


@pytest.mark.parametrize("command", ["run", "compare"])
def test_bad_scenario_is_one_clean_error_line(capsys, bad_scenario, command):
    rc = main([command, str(bad_scenario), "--duration", "0.1"])
    out, err = capsys.readouterr()
    assert rc == 2
    assert out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("pyfc: error:")
    assert "controller.gain" in lines[0] and "unknown key" in lines[0]
    assert "Traceback" not in err


def test_unknown_scenario_name_exit_2(capsys):
    assert main(["run", "no-such-scenario"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("pyfc: error:") and "example1" in err and len(err.strip().splitlines()) == 1


def test_invalid_controller_value_exit_2(capsys, tmp_path):
    from importlib import resources
    text = (resources.files("pyfc.scenarios") / "example1.toml").read_text()
    path = tmp_path / "neg.toml"
    path.write_text(text.replace("kappa = 0.01", "kappa = -0.01"))
    assert main(["run", str(path), "--duration", "0.1"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("pyfc: error:") and "kappa" in err and "Traceback" not in err


@pytest.mark.parametrize("argv", [
    ["run", "example1", "--dt", "-1"],
    ["run", "example1", "--dt", "0"],
    ["run", "example1", "--dt", "nan"],
    ["run", "example1", "--duration", "inf"],
    ["run", "example1", "--duration", "soon"],
    ["run", "example1", "--quantizer", "cubic"],
    ["run", "example1", "--real", "float16"],
    ["compare", "example1", "--real", "double"],
    ["compare", "example1", "--dt", "-1"],
    ["frobnicate"],
    [],
])
def test_argparse_rejects(capsys, argv):
    with pytest.raises(SystemExit) as info:
        main(argv)
    assert info.value.code == 2
    err = capsys.readouterr().err
    lines = err.strip().splitlines()  # one line, like every other refusal
    assert len(lines) == 1 and lines[0].startswith("pyfc") and "error:" in lines[0] and "--help" in lines[0], err


def test_dt_message_says_why(capsys):
    with pytest.raises(SystemExit):
        main(["run", "example1", "--dt", "-1"])
    assert re.search(r"--dt: must be a finite number > 0, got -1", capsys.readouterr().err)


PAPER_TABLE1 = {"hysteresis": [14506, 9007, 24900], "log": [15662, 10152, 27456], "none": [49977, 49972, 49981]}


def test_compare_prints_three_methods_and_the_paper(capsys):
    rc = main(["compare", "example1", "--duration", "5"])
    out = capsys.readouterr().out
    assert rc == 0
    lines = out.splitlines()
    assert lines[0].startswith("scenario example1")
    for method, paper in PAPER_TABLE1.items():
        first = [line for line in lines if line.split()[:1] == [method]]
        assert len(first) == 1, method
        assert int(first[0].split()[3]) == paper[0]  # method, agent, pyfc, paper
        start = lines.index(first[0])
        block = lines[start:start + 4]
        assert [int(row.split()[-3 if i == 0 else -2]) for i, row in enumerate(block[:3])] == paper
        assert block[3].split()[0] == "total" and int(block[3].split()[-1]) == sum(paper)


def test_compare_json(capsys):
    assert main(["compare", "example1", "--duration", "1", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert set(d) == {"scenario", "real", "runs", "paper"} and d["real"] == "float64"
    assert set(d["runs"]) == {"hysteresis", "log", "none"}
    for q, m in d["runs"].items():
        check_schema(m, 100, bus=False)
        assert m["quantizer"] == q
    assert d["paper"]["hysteresis"] == PAPER_TABLE1["hysteresis"]


# -------------------------------------------------- clean errors for bad output paths and paper tables

def test_unwritable_out_is_a_clean_error(capsys, tmp_path):
    rc = main(["run", "example1", "--duration", "0.1", "--out", str(tmp_path / "no" / "such" / "f.npz")])
    assert rc == 2
    assert capsys.readouterr().err.startswith("pyfc: error:")


def test_short_paper_table_is_a_clean_error(capsys, tmp_path):
    from importlib import resources
    text = (resources.files("pyfc.scenarios") / "example1.toml").read_text()
    path = tmp_path / "short.toml"
    path.write_text(text.replace("hysteresis = [14506, 9007, 24900]", "hysteresis = [14506]"))
    rc = main(["compare", str(path), "--duration", "0.1"])
    assert rc == 2


# ------------------------------------------------------------- console script

def _pyfc():
    exe = shutil.which("pyfc")
    assert exe is not None, "the pyfc console script is not on PATH (is the venv active?)"
    return exe


def test_console_script_run_json():
    proc = subprocess.run([_pyfc(), "run", "example1", "--duration", "5", "--json"],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == ""
    lines = proc.stdout.strip().splitlines()
    assert len(lines) == 1
    m = json.loads(lines[0])
    check_schema(m, 500)
    assert m["scenario"] == "example1" and m["bounded"] is True


def test_console_script_bad_file(bad_scenario):
    proc = subprocess.run([_pyfc(), "run", str(bad_scenario)], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    assert proc.stdout == ""
    assert "Traceback" not in proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("pyfc: error:") and "controller.gain" in lines[0]


def test_a_scenario_that_does_not_fit_the_bus_is_warned_about(capsys):
    # example1: 605 bits per tick at 100 ticks/s = 60.5 kbit/s worst case; 50 kbit/s cannot carry it
    rc = main(["run", "example1", "--duration", "0.1", "--bitrate", "50000"])
    out, err = capsys.readouterr()
    assert rc == 0
    assert "WARNING" in out and "121.0 %" in out
    assert "does not fit" in out and "warning" in err
    rc = main(["run", "example1", "--duration", "0.1", "--bitrate", "1000000"])
    out, err = capsys.readouterr()
    assert "WARNING" not in out and "6.0 %" in out and err == ""


# ------------------------------------------------------------- long runs: --record-every, steady state

def _no_constants(name):
    raise AssertionError(f"JSON token {name} is not valid JSON")


def test_run_record_every_writes_every_kth_sample_and_keeps_the_metrics(tmp_path, capsys):
    full, part = tmp_path / "full.npz", tmp_path / "part.npz"
    assert main(["run", "example1", "--duration", "5", "--out", str(full), "--json"]) == 0
    m_full = json.loads(capsys.readouterr().out, parse_constant=_no_constants)
    assert main(["run", "example1", "--duration", "5", "--record-every", "7", "--out", str(part), "--json"]) == 0
    m_part = json.loads(capsys.readouterr().out, parse_constant=_no_constants)
    assert m_part == m_full  # the metrics use every tick
    with np.load(full) as f, np.load(part) as p:
        assert int(f["record_every"]) == 1 and int(p["record_every"]) == 7
        for key in ("t", "x", "u", "qu", "theta", "lam", "yr", "t_u"):
            a = f[key]
            want = a[::7] if (len(a) - 1) % 7 == 0 else np.concatenate([a[::7], a[-1:]])
            np.testing.assert_array_equal(p[key], want, err_msg=key)
        assert p["t"][-1] == f["t"][-1] == pytest.approx(5.0)
        np.testing.assert_array_equal(f["t_u"], f["t"][:-1])


@pytest.mark.parametrize("bad", ["0", "-2", "2.5", "many"])
def test_record_every_must_be_a_positive_integer(capsys, bad):
    with pytest.raises(SystemExit) as info:
        main(["run", "example1", "--record-every", bad])
    assert info.value.code == 2
    assert re.search(r"--record-every: must be an integer >= 1, got '?" + re.escape(bad), capsys.readouterr().err)


def test_run_reports_steady_jumps_per_s_in_json_and_text(capsys):
    _, m = run_json(capsys, "example1", "--duration", "10")
    assert m["tail_window_s"] == [9.0, 10.0]
    rates = [a["steady_jumps_per_s"] for a in m["agents"]]
    assert all(r > 0 for r in rates) and m["steady_jumps_per_s"] == pytest.approx(sum(rates))
    assert all(a["jumps"] >= a["steady_jumps_per_s"] * 1.0 for a in m["agents"])  # the tail is 1 s of 10
    assert m["drift_window_s"] == [5.0, 10.0]
    for a in m["agents"]:
        assert len(a["drift_per_1e4_s"]["lambda"]) == 2 and a["drift_per_1e4_s"]["theta_norm"][0] is None
    assert main(["run", "example1", "--duration", "10"]) == 0
    out = capsys.readouterr().out
    line = [x for x in out.splitlines() if x.startswith("jumps/s over the last 10 % (t = 9-10 s):")]
    assert len(line) == 1, out
    printed = [float(v) for v in line[0].split(":", 1)[1].split("(")[0].split()]
    assert printed == [round(r, 1) for r in rates]
    assert f"(total {m['steady_jumps_per_s']:.1f})" in line[0]
    assert "largest estimate drift per 1e4 s (t = 5-10 s): lambda" in out


def test_compare_reports_steady_jumps_per_s(capsys):
    assert main(["compare", "example1", "--duration", "2", "--record-every", "9", "--json"]) == 0
    d = json.loads(capsys.readouterr().out, parse_constant=_no_constants)
    for m in d["runs"].values():
        assert m["tail_window_s"] == [1.8, 2.0] and m["steady_jumps_per_s"] is not None
    assert main(["compare", "example1", "--duration", "2"]) == 0
    lines = capsys.readouterr().out.splitlines()
    steady = [x for x in lines if "jumps/s over the last 10 % (t = 1.8-2 s):" in x]
    assert len(steady) == 3  # one per quantizer, after its total row
    for q, line in zip(("hysteresis", "log", "none"), steady):
        total = lines[lines.index(line) - 1]
        assert total.split()[0] == "total"
        assert f"(total {d['runs'][q]['steady_jumps_per_s']:.1f})" in line


def test_a_bad_out_path_fails_before_the_run(capsys, tmp_path, monkeypatch):
    import pyfc.cli as cli

    def no_run(*a, **k):
        raise AssertionError("the run started")

    monkeypatch.setattr(cli, "simulate", no_run)
    monkeypatch.setattr("pyfc.can.inprocess.run_virtual", no_run)
    for bus in ("direct", "virtual"):
        rc = main(["run", "example1", "--duration", "86400", "--bus", bus, "--out", str(tmp_path / "no" / "f.npz")])
        assert rc == 2
        err = capsys.readouterr().err
        assert err.startswith("pyfc: error:") and "No such file or directory" in err


def test_out_is_neither_left_behind_nor_clobbered_when_the_run_errs(capsys, tmp_path):
    new, old = tmp_path / "new.npz", tmp_path / "old.npz"
    old.write_bytes(b"an earlier record")
    for path in (new, old):  # faults need frames: an error after --out was checked
        assert main(["run", "example1", "--duration", "1", "--loss", "0.1", "--out", str(path)]) == 2
        assert "need frames" in capsys.readouterr().err
    assert not new.exists() and old.read_bytes() == b"an earlier record"
    assert main(["run", "example1", "--duration", "1", "--out", str(tmp_path / "plain")]) == 0
    assert (tmp_path / "plain.npz").is_file()  # numpy's .npz suffix, as before
