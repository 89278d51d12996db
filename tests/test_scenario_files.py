"""Scenario TOML files: the shipped ones load with the paper's values; broken ones
raise ScenarioError naming the offending key."""
import copy
import json
import re
import tomllib
from importlib import resources

import numpy as np
import pytest

from pyfc import scenario as sc_mod
from pyfc.scenario import ScenarioError, load, shipped


def test_shipped_list():
    names = shipped()
    assert {"example1", "example2"} <= set(names)
    assert names == sorted(names)


@pytest.mark.parametrize("name", shipped())
def test_every_shipped_scenario_loads(name):
    sc = load(name)
    assert sc.name == name
    N, n = sc.n_agents, sc.order
    assert len(sc.configs) == N and all(c.order == n for c in sc.configs)
    assert sc.x0.shape == (N, n)
    assert sc.duration > 0 and 0 < sc.dt <= sc.duration
    assert sc.source.endswith(f"{name}.toml")


def test_example1_matches_the_paper():
    sc = load("example1")
    assert sc.n_agents == 3 and sc.order == 2
    np.testing.assert_array_equal(sc.graph.adjacency, [[0, 1, 1], [1, 0, 1], [1, 1, 0]])
    np.testing.assert_array_equal(sc.graph.pinning, [1, 0, 0])
    np.testing.assert_array_equal(sc.configs[1].c, [0.35, 0.01])  # agent 2
    np.testing.assert_array_equal(sc.configs[0].c, [0.15, 0.05])
    np.testing.assert_array_equal(sc.x0, [[0.6, 0.45], [0.65, 0.6], [0.75, 0.6]])
    assert [c.m for c in sc.configs] == [0.5, 0.25, 0.25]
    assert [c.p for c in sc.configs] == [0.1, 0.08, 0.08]
    for c in sc.configs:
        assert c.quantizer.kind == "hysteresis"
        assert c.quantizer.u_min == 0.01
        assert c.quantizer.delta == 0.1
        assert c.gamma[1] == 3.0  # Gamma_{i,2} = 3 I
        assert list(c.powers) == [3]
        assert c.fls[0] is None and c.fls[1].n_rules == 5 and c.fls[1].n_inputs == 2
    assert sc.reference.offset == 2.0
    np.testing.assert_array_equal(sc.reference.derivatives(123.0, 2), [2.0, 0.0, 0.0])
    assert sc.duration == 500.0 and sc.dt == 0.01
    assert sc.paper["hysteresis"] == [14506, 9007, 24900]


def test_example2_matches_the_paper():
    sc = load("example2")
    assert sc.n_agents == 3 and sc.order == 3
    np.testing.assert_array_equal(sc.configs[2].c, [0.005, 0.005, 0.005])
    np.testing.assert_array_equal(sc.x0, [[0.6, 0.2, 0.1], [0.55, 0.2, 0.2], [0.4, 0.2, 0.1]])
    assert all(c.quantizer.u_min == 0.02 for c in sc.configs)
    assert all(c.gamma[2] == 0.1 for c in sc.configs)
    assert sc.reference.offset == 0.7
    assert sc.duration == 800.0 and sc.dt == 0.01
    assert sc.plant.order == 3
    assert sc.paper["hysteresis"] == [64428, 17719, 50334]


def test_load_by_path_equals_load_by_name(tmp_path):
    text = (resources.files("pyfc.scenarios") / "example1.toml").read_text()
    path = tmp_path / "copy.toml"
    path.write_text(text)
    by_path, by_name = load(str(path)), load("example1")
    assert by_path.source == str(path)
    np.testing.assert_array_equal(by_path.x0, by_name.x0)
    assert [list(c.c) for c in by_path.configs] == [list(c.c) for c in by_name.configs]


# ------------------------------------------------------------------ broken files

def _toml(data: dict) -> str:
    """A small TOML writer: scalars and (nested) lists via JSON, tables as [sections]."""
    lines, tables = [], []

    def emit(d, prefix):
        for k, v in d.items():
            if isinstance(v, dict):
                tables.append((f"{prefix}{k}", v))
            else:
                lines.append(f"{k} = {json.dumps(v)}")

    emit(data, "")
    while tables:
        name, d = tables.pop(0)
        lines.append(f"\n[{name}]")
        sub = []
        for k, v in d.items():
            if isinstance(v, dict):
                sub.append((f"{name}.{k}", v))
            else:
                lines.append(f"{k} = {json.dumps(v)}")
        tables[:0] = sub
    return "\n".join(lines) + "\n"


@pytest.fixture
def base():
    return tomllib.loads((resources.files("pyfc.scenarios") / "example1.toml").read_text())


def _write(tmp_path, data) -> str:
    path = tmp_path / "broken.toml"
    path.write_text(_toml(data) if isinstance(data, dict) else data)
    return str(path)


def test_writer_round_trips_the_base(tmp_path, base):
    sc = load(_write(tmp_path, base))
    np.testing.assert_array_equal(sc.configs[1].c, [0.35, 0.01])
    assert sc.configs[0].fls[1].n_rules == 5


def _order3(d):
    c = d["controller"]
    c.update(order=3, powers=[3, 3], c=0.1, gamma=1.0, lambda0=0.0)
    c["fuzzy"]["steps"] = [3]
    d["plant"]["initial_state"] = [0.5, 0.1, 0.0]


def _strict(f):
    def edit(d):
        d["plant"] = {"model": "strict-feedback", "f": f, "initial_state": [0.5, 0.1]}
    return edit


def _set(path, value):
    def edit(d):
        *head, last = path.split(".")
        for k in head:
            d = d[k]
        d[last] = value
    return edit


def _del(path):
    def edit(d):
        *head, last = path.split(".")
        for k in head:
            d = d[k]
        del d[last]
    return edit


BROKEN = [
    pytest.param(_del("graph"), [r"\bgraph: missing"], id="missing-graph"),
    pytest.param(_del("controller"), [r"\bcontroller: missing"], id="missing-controller"),
    pytest.param(_del("name"), [r"\bname: missing"], id="missing-name"),
    pytest.param(_del("graph.pinning"), [r"graph\.pinning: missing"], id="missing-pinning"),
    pytest.param(_set("graph.adjacency", [[0, 1, 1], [0, 0, 1], [1, 1, 0]]), [r"\bgraph\b", r"symmetric"],
                 id="asymmetric-adjacency"),
    pytest.param(_set("graph.pinning", [0, 0, 0]), [r"\bgraph\b", r"pinned"], id="no-pinned-agent"),
    pytest.param(_set("graph.adjacency", [[0, 1, 0], [1, 0, 0], [0, 0, 0]]), [r"\bgraph\b", r"connected"],
                 id="disconnected"),
    pytest.param(_set("controller.gain", 2.0), [r"controller\.gain: unknown key"], id="unknown-key"),
    pytest.param(_set("plant.colour", "red"), [r"plant\.colour: unknown key"], id="unknown-plant-key"),
    pytest.param(_set("surprise", 1), [r"\bsurprise: unknown key"], id="unknown-top-key"),
    pytest.param(_set("controller.fuzzy.width", 1), [r"controller\.fuzzy\.width: unknown key"],
                 id="unknown-fuzzy-key"),
    pytest.param(_set("simulation.dt", "fast"), [r"simulation\.dt: must be a finite number", "'fast'"],
                 id="dt-string"),
    pytest.param(_set("simulation.dt", -0.01), [r"simulation\.dt"], id="dt-negative"),
    pytest.param(_set("simulation.dt", 1000.0), [r"simulation\.dt"], id="dt-above-duration"),
    pytest.param(_set("simulation.duration", 0.0), [r"simulation\.duration"], id="duration-zero"),
    pytest.param(_set("simulation.substeps", 1.5), [r"simulation\.substeps: must be an integer"],
                 id="substeps-float"),
    pytest.param(_set("controller.order", "two"), [r"controller\.order: must be an integer"], id="order-string"),
    pytest.param(_set("controller.order", 5), [r"controller\.order"], id="order-5"),
    pytest.param(_set("controller.powers", [2]), [r"controller\.powers"], id="powers-even"),
    pytest.param(_set("controller.c", [[0.1, 0.2, 0.3]]), [r"controller\.c: give one number"], id="c-shape"),
    pytest.param(_set("controller.c", [0.1, 0.2, 0.3]), [r"controller\.c:"], id="c-three-steps"),
    pytest.param(_set("controller.c", [[0.1, 0.2]] * 2), [r"controller\.c:"], id="c-two-agents"),
    pytest.param(_set("controller.c", "big"), [r"controller\.c: must be a number"], id="c-string"),
    pytest.param(_set("controller.m", [0.5, 0.25]), [r"controller\.m:.*one per agent"], id="m-two-agents"),
    pytest.param(_set("controller.root_mode", "approx"), [r"controller\.root_mode"], id="root_mode"),
    pytest.param(_set("controller.phi_max", -1.0), [r"controller\.phi_max"], id="phi_max-negative"),
    pytest.param(_set("controller.fuzzy.steps", [3]), [r"controller\.fuzzy\.steps"], id="fuzzy-step-3"),
    pytest.param(_set("controller.fuzzy.sigma", 0.0), [r"controller\.fuzzy\.sigma"], id="fuzzy-sigma"),
    pytest.param(_set("controller.fuzzy.centres", list(range(17))), [r"controller\.fuzzy\.centres"],
                 id="fuzzy-too-many-rules"),
    pytest.param(_set("quantizer.kind", "cubic"), [r"quantizer\.kind", "'cubic'"], id="quantizer-kind"),
    pytest.param(_set("quantizer.reading", "loose"), [r"quantizer\.reading"], id="quantizer-reading"),
    pytest.param(_set("quantizer.u_min", 0.0), [r"quantizer\.u_min"], id="quantizer-u_min"),
    pytest.param(_set("quantizer.delta", 1.0), [r"quantizer\.delta"], id="quantizer-delta"),
    pytest.param(_set("plant.model", "example9"), [r"plant\.model", "'example9'"], id="plant-model"),
    pytest.param(_set("plant.initial_state", [0.6, 0.45, 0.1]), [r"plant\.initial_state"], id="x0-shape"),
    pytest.param(_order3, [r"plant\.model", r"order 2", r"controller\.order is 3"], id="order-mismatch"),
    pytest.param(_strict(["0", "foo(x1)"]), [r"plant\.f\[1\]", r"unknown names \['foo'\]"], id="f-unknown-name"),
    pytest.param(_strict(["0", "x3"]), [r"plant\.f\[1\]", r"'x3'"], id="f-state-beyond-order"),
    pytest.param(_strict(["0", "x1.__class__"]), [r"plant\.f\[1\]", r"unknown names"], id="f-attribute"),
    pytest.param(_strict(["0", "sin("]), [r"plant\.f\[1\]", r"invalid expression"], id="f-syntax"),
    pytest.param(_strict(["0"]), [r"plant\.f: must list 2"], id="f-wrong-count"),
    pytest.param(_set("reference.offset", "two"), [r"reference\.offset"], id="reference-offset"),
    pytest.param(_set("paper", 3), [r"\bpaper: must be a table"], id="paper-not-table"),
    pytest.param(_set("graph", 3), [r"\[graph\] must be a table"], id="graph-not-table"),
]


@pytest.mark.parametrize("edit, patterns", BROKEN)
def test_broken_scenario_names_the_key(tmp_path, base, edit, patterns):
    data = copy.deepcopy(base)
    edit(data)
    path = _write(tmp_path, data)
    with pytest.raises(ScenarioError) as info:
        load(path)
    text = str(info.value)
    assert text.startswith(path + ": "), text  # every message says which file
    for pat in patterns:
        assert re.search(pat, text), f"{pat!r} not in {text!r}"
    assert "\n" not in text


def test_invalid_toml_syntax(tmp_path):
    path = _write(tmp_path, 'name = "x"\n[graph\nadjacency = [[0]]\n')
    with pytest.raises(ScenarioError, match=r"not valid TOML.*line 2") as info:
        load(path)
    assert path in str(info.value)


def test_scenario_error_is_a_value_error():
    assert issubclass(ScenarioError, ValueError)


def test_nonexistent_file(tmp_path):
    missing = str(tmp_path / "nope.toml")
    with pytest.raises(ScenarioError, match="not found") as info:
        load(missing)
    assert missing in str(info.value)


def test_directory_is_not_a_scenario(tmp_path):
    # issue 11: it said "not found"; the directory is there, it is just not a file
    with pytest.raises(ScenarioError, match=r"is a directory, not a scenario file") as info:
        load(str(tmp_path))
    assert str(info.value).startswith(f"{tmp_path}: ")


def test_unknown_scenario_name_lists_shipped():
    with pytest.raises(ScenarioError, match=r"no scenario named 'example7'") as info:
        load("example7")
    for name in shipped():
        assert name in str(info.value)


# Values that parse but that the controller refuses: today they pass load() and fail later in
# Controllers with "agent 1 configuration: agent gains c_1..c_n must be ..." (no key named).
@pytest.mark.parametrize("key, value", [("c", -1.0), ("m", 0.0), ("kappa", -0.01), ("powers", [11]),
                                        ("gamma", 0.0), ("eps_bar", -0.1)])
def test_out_of_range_controller_values_are_scenario_errors(tmp_path, base, key, value):
    data = copy.deepcopy(base)
    data["controller"][key] = value
    with pytest.raises(ScenarioError, match=rf"controller\.{key}\b"):
        load(_write(tmp_path, data))


def test_with_quantizer_replaces_kind_only():
    sc = load("example1")
    log = sc.with_quantizer("log")
    assert all(c.quantizer.kind == "log" for c in log.configs)
    assert all(c.quantizer.kind == "hysteresis" for c in sc.configs)
    assert log.configs[0].quantizer.u_min == sc.configs[0].quantizer.u_min
    assert sc_mod.Scenario is type(log)
