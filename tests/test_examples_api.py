"""The worked examples in examples/ (the Python API), run as a user runs them: as scripts."""
import json
import pathlib
import shutil
import subprocess
import sys

import pytest

EXAMPLES = pathlib.Path(__file__).resolve().parent.parent / "examples"


def run_example(name: str, *args: str, cwd: pathlib.Path) -> subprocess.CompletedProcess:
    # from a scratch folder, so that the checkout's pyfc/ cannot shadow the installed package
    return subprocess.run([sys.executable, str(EXAMPLES / name), *args], capture_output=True, text=True,
                          timeout=300, cwd=cwd)


def test_figure2_prints_pyfc_runs_metrics_and_draws(tmp_path):
    png = tmp_path / "fig2.png"
    proc = run_example("figure2.py", "--json", "--out", str(png), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    ours = json.loads(proc.stdout)
    exe = shutil.which("pyfc")
    if exe is None:
        pytest.skip("no pyfc console script on PATH (is the venv's bin on PATH?)")
    cli = subprocess.run([exe, "run", "example1", "--json"], capture_output=True, text=True, timeout=300,
                         cwd=tmp_path)
    assert cli.returncode == 0, cli.stderr
    theirs = json.loads(cli.stdout)
    assert theirs.pop("real") == "float64"
    theirs.pop("bus")  # the CAN bus model: the CLI's, not a metric
    assert ours == theirs  # every metric, to the last digit printed
    assert ours["steps"] == 50_000 and ours["bounded"]
    assert max(a["tail_max_abs_error"] for a in ours["agents"]) < 1e-3  # Figure 2: every y_i on y_r = 2
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        assert "matplotlib is not installed" in proc.stderr and not png.exists()
    else:
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000


def test_figure2_short_run_matches_the_cli_too(tmp_path):
    proc = run_example("figure2.py", "--json", "--duration", "20", "--quantizer", "log", "--out",
                       str(tmp_path / "f.png"), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    exe = shutil.which("pyfc")
    if exe is None:
        pytest.skip("no pyfc console script on PATH")
    cli = json.loads(subprocess.run([exe, "run", "example1", "--json", "--duration", "20", "--quantizer", "log"],
                                    capture_output=True, text=True, timeout=300, cwd=tmp_path).stdout)
    del cli["real"], cli["bus"]
    assert json.loads(proc.stdout) == cli


def test_ring10_built_in_code_converges(tmp_path):
    proc = run_example("ring10.py", "--json", cwd=tmp_path)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    m = json.loads(proc.stdout)
    assert m["converged"] and m["bounded"] and m["scenario"] == "ring10"
    assert len(m["agents"]) == 10 and m["steps"] == 200_000
    for a in m["agents"]:
        assert a["tail_max_abs_error"] < 0.02 and a["final_abs_error"] < 1e-3, a


def test_ring10_too_short_a_horizon_says_not_converged(tmp_path):
    proc = run_example("ring10.py", "--duration", "100", cwd=tmp_path)
    assert proc.returncode == 1 and "NOT converged" in proc.stdout
