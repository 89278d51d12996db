"""Small things a new user meets first: --version, where --plot wrote, progress outside a
terminal, and the import from a source checkout that has no compiled core."""
import os
import pathlib
import shutil
import subprocess
import sys

import can
import pytest

import pyfc
from pyfc.cli import main
from pyfc.sim import Progress

ROOT = pathlib.Path(__file__).resolve().parents[1]


def test_version_names_the_package_its_cores_and_python_can(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0
    out = capsys.readouterr().out.strip()
    assert out.startswith(f"pyfc {pyfc.__version__}:") and f"python-can {can.__version__}" in out
    assert "double (pyfc._core)" in out and "float32 (pyfc._core_f32)" in out
    assert len(out.splitlines()) == 1


def test_plot_says_where_it_wrote(tmp_path, capsys):
    pytest.importorskip("matplotlib")
    rc = main(["run", "example1", "--duration", "2", "--plot", str(tmp_path)])
    assert rc == 0
    err = capsys.readouterr().err
    written = sorted(p.name for p in tmp_path.iterdir())
    line = next(ln for ln in err.splitlines() if ln.startswith("pyfc: wrote"))
    head, names = line.rsplit(": ", 1)
    assert head == f"pyfc: wrote {len(written)} figures into {tmp_path}" and len(written) > 1
    assert sorted(names.split(", ")) == written


class FakeClock:
    def __init__(self):
        self.t = 0.0

    def __call__(self):
        return self.t


@pytest.mark.parametrize("mode, quiet", [("lines", 0.0), ("auto", 10.0)])
def test_progress_lines_report_each_tenth_once_outside_a_terminal(monkeypatch, capsys, mode, quiet):
    clock = FakeClock()
    monkeypatch.setattr("pyfc.sim.time.monotonic", clock)
    monkeypatch.setattr(sys.stderr, "isatty", lambda: False)
    p = Progress(1000, mode=mode)
    assert p.mode == "lines"
    for k in range(0, 1001, 5):
        clock.t = k * 0.02  # 20 s in all
        p(k)
    p.close()
    lines = capsys.readouterr().err.splitlines()
    first = 10 * max(1, int(10 * (quiet / 20.0)))  # auto: silent for the first 10 s
    assert [int(ln.split()[1]) for ln in lines] == list(range(first, 101, 10))
    assert lines[-1].startswith("pyfc: 100 % (1000 of 1000 ticks")


def test_progress_none_and_bad_modes(capsys):
    p = Progress(10, mode="none")
    for k in range(11):
        p(k)
    assert capsys.readouterr().err == ""
    with pytest.raises(ValueError, match="progress must be one of auto, bar, lines, none"):
        Progress(10, mode="sometimes")


def test_progress_flag_is_checked_by_the_parser(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["run", "example1", "--progress", "sometimes"])
    assert exc.value.code == 2
    assert "--progress" in capsys.readouterr().err


def test_importing_a_checkout_without_its_core_says_how_to_build_it(tmp_path):
    """The source tree's pyfc/ (copied without any compiled module) shadows the installed one
    when Python starts in the checkout: one line that says what is missing and how to build it."""
    shutil.copytree(ROOT / "pyfc", tmp_path / "pyfc", ignore=shutil.ignore_patterns("*.so", "*.pyd", "__pycache__"))
    out = subprocess.run([sys.executable, "-c", "import pyfc"], cwd=tmp_path, capture_output=True, text=True,
                         env={k: v for k, v in os.environ.items() if k != "PYTHONPATH"}, timeout=60)
    assert out.returncode != 0
    last = out.stderr.strip().splitlines()[-1]
    assert last.startswith("ImportError: pyfc's C extension pyfc._core is not built here")
    assert "pip install ." in last and "build_ext --inplace" in last
