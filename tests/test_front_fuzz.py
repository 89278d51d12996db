"""Issue 11, item 2: the front end fuzzed with hypothesis (its own strategies, derandomized).

The property, for the scenario loader and for the command line alike: an input either runs or
is refused with exit status 2 (a ScenarioError) and a single line that names the file and the key,
or the flag. Never another exception, a traceback, or a hang (each run is a few ticks long).
"""
import copy
import math
import re
import tomllib
from importlib import resources

import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from pyfc.cli import main
from pyfc.scenario import ScenarioError, load, parse, shipped
from pyfc.sim import simulate

SOURCE = "fuzz.toml"
BASES = {name: tomllib.loads((resources.files("pyfc.scenarios") / f"{name}.toml").read_text()) for name in shipped()}
FUZZ = settings(derandomize=True, database=None, deadline=None, max_examples=150,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])


def _paths(d, prefix=()):
    """Every key path of a nested dict (tables and leaves)."""
    for k, v in d.items():
        yield prefix + (k,)
        if isinstance(v, dict):
            yield from _paths(v, prefix + (k,))


def _parent(d, path):
    for k in path[:-1]:
        d = d[k]
    return d


# values of every TOML type, odd ones favoured: wrong types, out of range, non-finite, huge, tiny
scalars = st.one_of(
    st.sampled_from([0, -1, 1, 2, 3, 17, 2**63 - 1, -2**63, 0.0, -0.0, -1.0, 1e-300, 5e-324, 1e300, 1e-9, 0.999999,
                     math.inf, -math.inf, math.nan, True, False, "", "auto", "robust", "0.15", "1", "x1**2",
                     "9**9**9", "'abc'", "sin(", "exp(x1)", "hysteresis", "none", "int16", "float32"]),
    st.integers(-10**6, 10**6),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=12),
)
values = st.recursive(scalars, lambda inner: st.one_of(st.lists(inner, max_size=5),
                                                       st.dictionaries(st.text(max_size=6), inner, max_size=3)),
                      max_leaves=12)


@st.composite
def scenarios(draw):
    """A shipped scenario with a few keys dropped, retyped, pushed out of range, or added."""
    name = draw(st.sampled_from(sorted(BASES)))
    data = copy.deepcopy(BASES[name])
    for _ in range(draw(st.integers(1, 3))):
        paths = list(_paths(data))
        if not paths:
            break
        path = draw(st.sampled_from(paths))
        parent, key = _parent(data, path), path[-1]
        old = parent[key]
        action = draw(st.sampled_from(["drop", "retype", "scale", "unknown", "element"]))
        if action == "drop":
            del parent[key]
        elif action == "retype":
            parent[key] = draw(values)
        elif action == "scale" and isinstance(old, (int, float)) and not isinstance(old, bool):
            parent[key] = old * draw(st.sampled_from([0, -1, 1e-12, 1e12, 1e300, 2, 0.5]))
        elif action == "unknown":
            target = old if isinstance(old, dict) else parent
            target[draw(st.sampled_from(["surprise", "n_levels", "simulaton", key + "s"]))] = draw(values)
        elif action == "element" and isinstance(old, list) and old:
            old[draw(st.integers(0, len(old) - 1))] = draw(values)
    return data


def _one_line_naming_the_file(exc: ScenarioError) -> None:
    text = str(exc)
    assert "\n" not in text, text
    assert text.startswith(SOURCE + ": "), text
    assert len(text) > len(SOURCE) + 4


@FUZZ
@given(scenarios())
def test_the_loader_runs_or_names_the_file_and_key(data):
    try:
        sc = parse(data, SOURCE)
    except ScenarioError as exc:
        event("refused")
        _one_line_naming_the_file(exc)
        return
    event("loaded")
    result = simulate(sc, duration=3 * sc.dt)  # a few ticks: it runs, bounded or stopped with a reason
    assert result.steps == 3 or result.failure


@st.composite
def edited_text(draw):
    """The text of a shipped scenario edited as a hand might: a line dropped or doubled, a value
    replaced by a TOML literal, a byte that is not UTF-8."""
    name = draw(st.sampled_from(sorted(BASES)))
    lines = (resources.files("pyfc.scenarios") / f"{name}.toml").read_text().splitlines()
    for _ in range(draw(st.integers(1, 3))):
        i = draw(st.integers(0, len(lines) - 1))
        action = draw(st.sampled_from(["drop", "double", "value", "typo", "bytes"]))
        if action == "drop":
            del lines[i]
        elif action == "double":
            lines.insert(i, lines[i])
        elif action == "value" and "=" in lines[i] and not lines[i].lstrip().startswith("#"):
            key = lines[i].split("=", 1)[0]
            lit = draw(st.sampled_from(['"x"', "true", "nan", "-inf", "1e400", "[]", "[[]]", '["1", 2]', "{}",
                                        "-1", "0", "1e-320", "[1, true]", "2024-01-01", '"""a\nb"""']))
            lines[i] = f"{key}= {lit}"
        elif action == "typo" and lines[i].startswith("["):
            lines[i] = lines[i][:-2] + lines[i][-1]
        elif action == "bytes":
            lines[i] += "\udcff"  # written with surrogateescape: a raw 0xff byte
    return "\n".join(lines) + "\n"


@FUZZ
@given(edited_text())
def test_edited_files_run_or_name_the_file(tmp_path, text):
    path = tmp_path / SOURCE
    path.write_bytes(text.encode("utf-8", "surrogateescape"))
    try:
        sc = load(str(path))
    except ScenarioError as exc:
        msg = str(exc)
        assert "\n" not in msg and msg.startswith(f"{path}: "), msg
        return
    simulate(sc, duration=3 * sc.dt)


# ------------------------------------------------------------------ the command line

numbers = st.one_of(
    st.sampled_from(["0", "-1", "1", "0.5", "nan", "inf", "-inf", "1e-300", "1e300", "3", "1e-9", "0.25", "100",
                     "x", "", "1:2", "0x10", "1e999", "-0"]),
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.integers(-10**4, 10**4).map(str),
)
windows = st.one_of(
    st.tuples(st.integers(-2, 5), st.sampled_from(["0", "0.1", "0.3", "2", "nan", "-1", "x"]),
              st.sampled_from(["0", "0.2", "0.4", "inf", "5", ""])).map(lambda t: ":".join(map(str, t))),
    numbers,
)
restarts = st.one_of(st.tuples(st.integers(-2, 5), st.sampled_from(["0", "0.1", "0.2", "9", "nan", "-1"]))
                     .map(lambda t: ":".join(map(str, t))), numbers)
BAD = {
    "--dt": st.sampled_from(["1e-12", "0", "-0.01", "nan", "inf", "abc", "1e30"]),
    "--duration": st.sampled_from(["1e-9", "1e12", "1e300", "0", "-1", "nan", "never"]),
    "--quantizer": st.sampled_from(["cubic", ""]),
    "--real": st.just("float16"),
    "--record-every": st.sampled_from(["0", "-1", "2.5", "x"]),
    "--state-encoding": st.just("int8"), "--reference-encoding": st.just("int32"),
    "--silent": windows, "--restart": restarts,
}
GOOD = {
    "--dt": st.sampled_from(["0.01", "0.005", "0.02"]), "--duration": st.sampled_from(["0.05", "0.1", "0.2"]),
    "--quantizer": st.sampled_from(["hysteresis", "log", "none"]), "--real": st.sampled_from(["float64", "float32"]),
    "--record-every": st.sampled_from(["1", "7", "1000"]), "--bitrate": st.sampled_from(["5e5", "1e6", "1e4"]),
    "--data-bitrate": st.sampled_from(["2e6", "5e6"]),
    "--state-encoding": st.sampled_from(["int16", "int24", "float32"]),
    "--reference-encoding": st.sampled_from(["int16", "int24", "float32"]),
    "--state-lsb": st.sampled_from(["0.000244140625", "0.01", "0.5", "1e-6"]),
    "--reference-lsb": st.sampled_from(["0.000244140625", "0.001"]),
    "--timeout": st.sampled_from(["0.1", "0.01", "1"]), "--loss": st.sampled_from(["0", "0.1", "1"]),
    "--delay": st.sampled_from(["0", "1", "3"]), "--duplicate": st.sampled_from(["0", "0.2"]),
    "--corrupt": st.sampled_from(["0", "0.05"]), "--seed": st.sampled_from(["0", "7", "18446744073709551615"]),
    "--silent": st.sampled_from(["1:0:0.05", "2:0.01:0.5", "3:0:1"]), "--restart": st.sampled_from(["1:0.05", "3:0"]),
    "--event-threshold": st.sampled_from(["0", "0.01", "1e9"]), "--event-max-interval": st.sampled_from(["0.05", "1"]),
}
FLAGS = {f: st.one_of(GOOD[f], GOOD[f], GOOD[f], BAD.get(f, numbers), numbers) for f in GOOD}


@st.composite
def argvs(draw, out_dir):
    argv = ["run", draw(st.sampled_from(["example1"] * 4 + ["example2", "order4-ring", "no-such", str(out_dir)])),
            "--duration", "0.1"]
    if draw(st.sampled_from([True, True, False])):
        argv += ["--bus", draw(st.sampled_from(["codec"] * 4 + ["direct", "bogus"]))]
    for flag in draw(st.lists(st.sampled_from(sorted(FLAGS)), min_size=1, max_size=3)):
        argv += [flag, draw(FLAGS[flag])]
    if draw(st.sampled_from([False, False, False, True])):
        argv += ["--out", draw(st.sampled_from([str(out_dir / "r.npz"), str(out_dir / "no" / "r.npz"),
                                                str(out_dir), str(out_dir / "plain")]))]
    if draw(st.sampled_from([False] * 5 + [True])):
        argv += ["--plot", str(out_dir / "a-file")]
    if draw(st.booleans()):
        argv.append("--json")
    return argv


FLAG_NAMES = set(FLAGS) | {"--bus", "--out", "--plot", "--json"}


@pytest.fixture(scope="module")
def out_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("fuzz-cli")
    (d / "a-file").write_text("not a folder")
    return d


@settings(FUZZ, max_examples=200)
@given(data=st.data())
def test_cli_runs_or_names_the_flag(out_dir, capsys, data):
    argv = data.draw(argvs(out_dir), label="argv")
    try:
        rc = main(argv)
    except SystemExit as exc:  # argparse's refusals: one line naming the flag
        rc = exc.code
    out, err = capsys.readouterr()
    event(f"exit {rc}")
    assert "Traceback" not in err
    assert rc in (0, 2, 3), (argv, rc, err)
    if rc != 2:
        return
    assert out == "", (argv, out)
    lines = err.strip().splitlines()
    assert len(lines) == 1, (argv, err)
    line = lines[0]
    named = set(re.findall(r"--[a-z-]+", line)) & FLAG_NAMES or re.search(
        r"argument (scenario|command)|no scenario named|: is a directory", line)
    assert named, (argv, line)
