"""The public API (pyfc.__all__): load_scenario's three forms, Network from code and from a
scenario, simulate, tick-by-tick stepping, and that the surface is typed."""
import dataclasses
import inspect
import math
import pathlib
import tomllib
import typing
from importlib import resources

import numpy as np
import pytest

import pyfc
from pyfc import scenario as scenario_mod
from pyfc.sim import simulate as sim_simulate

EXAMPLE1 = resources.files("pyfc.scenarios") / "example1.toml"


def example1_dict() -> dict:
    return tomllib.loads(EXAMPLE1.read_text())


def canon(v):
    """A comparable form of a scenario's parts: dataclasses, arrays, Graphs, plants and bases by value."""
    if isinstance(v, pyfc.Scenario):
        return {f.name: canon(getattr(v, f.name)) for f in dataclasses.fields(v) if f.name != "source"}
    if dataclasses.is_dataclass(v):
        return (type(v).__name__, {f.name: canon(getattr(v, f.name)) for f in dataclasses.fields(v)})
    if isinstance(v, np.ndarray) or isinstance(v, (list, tuple)) and all(
            isinstance(e, (int, float)) and not isinstance(e, bool) for e in v) and len(v):
        a = np.asarray(v, dtype=np.float64)
        return ("array", a.shape, a.tobytes())
    if isinstance(v, (list, tuple)):
        return [canon(e) for e in v]
    if isinstance(v, dict):
        return {k: canon(e) for k, e in v.items()}
    if isinstance(v, pyfc.Graph):
        return ("graph", canon(v.adjacency), canon(v.pinning))
    if isinstance(v, pyfc.FuzzyBasis):
        return ("basis", canon(v.centres), canon(v.sigmas))
    if isinstance(v, pyfc.Reference):
        return ("reference", v.offset, v.amplitude, v.omega, v.phase)
    if isinstance(v, pyfc.ExamplePlant):
        from pyfc._core import ffi
        return ("plant", v.order, v.n_agents, bytes(ffi.buffer(v._p)))
    if isinstance(v, float) and math.isnan(v):
        return "nan"
    return v


def c_configs(sc: pyfc.Scenario) -> list[bytes]:
    """Each agent's configuration as the C core gets it (its fc_agent_config, byte for byte)."""
    from pyfc._core import ffi
    from pyfc.agent import _fill_config
    return [bytes(ffi.buffer(_fill_config(c, len(sc.graph.neighbours(i))))) for i, c in enumerate(sc.configs)]


def same_run(a: pyfc.Result, b: pyfc.Result) -> None:
    """Bit for bit: every recorded array and the metrics."""
    for k in ("t", "x", "u", "qu", "lam", "theta", "yr"):
        x, y = getattr(a, k), getattr(b, k)
        assert x.shape == y.shape and x.tobytes() == y.tobytes(), k
    assert a.metrics() == b.metrics()


# ---------------------------------------------------------------- load_scenario

def test_load_scenario_name_path_and_dict_are_the_same_scenario(tmp_path):
    by_name = pyfc.load_scenario("example1")
    path = tmp_path / "ex1.toml"
    path.write_text(EXAMPLE1.read_text())
    by_path = pyfc.load_scenario(path)  # a pathlib.Path
    by_str = pyfc.load_scenario(str(path))
    by_dict = pyfc.load_scenario(example1_dict())
    assert by_path.source == str(path) and by_dict.source == "<dict>"
    for other in (by_path, by_str, by_dict):
        assert isinstance(other, pyfc.Scenario)
        assert canon(other) == canon(by_name)
    same_run(pyfc.simulate(by_dict, duration=20.0), pyfc.simulate(by_name, duration=20.0))


def test_load_scenario_dict_takes_arrays_and_tuples():
    d = example1_dict()
    d["graph"]["adjacency"] = np.array(d["graph"]["adjacency"])
    d["controller"]["powers"] = (3,)
    d["plant"]["initial_state"] = np.array(d["plant"]["initial_state"])
    assert canon(pyfc.load_scenario(d)) == canon(pyfc.load_scenario("example1"))


@pytest.mark.parametrize("old, new, message", [
    ("adjacency = [[0, 1, 1], [1, 0, 1], [1, 1, 0]]", "", "graph.adjacency: missing (required)"),
    ("delta = 0.1 ", "delta = 1.5 ", "quantizer.delta: must lie in (0, 1)"),
    ("kappa = 0.01", "gama = 0.01", "controller.gama: unknown key (did you mean gamma?)"),
    ("[simulation]", "[simulaton]", "simulaton: unknown table"),
    ("u_min = 0.01", "u_min = 1e300", "quantizer.delta: the top level of 96 levels overflows"),
])
def test_load_scenario_dict_errors_are_the_files(tmp_path, old, new, message):
    text = EXAMPLE1.read_text()
    assert old in text
    text = text.replace(old, new, 1)
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(pyfc.ScenarioError) as from_file:
        pyfc.load_scenario(path)
    with pytest.raises(pyfc.ScenarioError) as from_dict:
        pyfc.load_scenario(tomllib.loads(text))
    assert str(from_file.value).startswith(f"{path}: ")
    assert str(from_dict.value).startswith("<dict>: ")
    assert str(from_file.value).replace(str(path), "<dict>") == str(from_dict.value)
    assert message in str(from_dict.value)


def test_load_scenario_refuses_other_types():
    with pytest.raises(pyfc.ScenarioError, match="a shipped name, a path to a TOML file or a dict"):
        pyfc.load_scenario(42)
    with pytest.raises(pyfc.ScenarioError, match="no scenario named 'nope'"):
        pyfc.load_scenario("nope")


# ---------------------------------------------------------------- Network from code

def example1_in_code() -> pyfc.Network:
    """pyfc/scenarios/example1.toml, written out in code."""
    def agent(c, m, p, lambda0):
        return pyfc.AgentConfig(
            order=2, c=c, m=m, p=p, powers=[3], gamma=[1.0, 3.0], chi=0.01, eta=1.0, eps_bar=0.01, kappa=0.01,
            fls=[None, pyfc.FuzzyBasis.grid([2.0, 1.0, 0.0, -1.0, -2.0], 2.0, 2)], theta0=[0.0, 0.2],
            lambda0=lambda0, root_mode="exact", phi_max=3.0, root_slope_eps=1e-5, gain_bound=0.5, theta_max=10.0,
            quantizer=pyfc.QuantizerSpec("hysteresis", u_min=0.01, delta=0.1, reading="relay"))

    agents = [agent([0.15, 0.05], 0.5, 0.1, [0.0, 0.2]), agent([0.35, 0.01], 0.25, 0.08, [0.0, 0.2]),
              agent([0.35, 0.01], 0.25, 0.08, [0.2, 0.2])]
    plant = pyfc.ExamplePlant("example1", 3, 0.02, 0.005)
    return pyfc.Network([[0, 1, 1], [1, 0, 1], [1, 1, 0]], [1, 0, 0], agents, plant,
                        x0=[[0.6, 0.45], [0.65, 0.6], [0.75, 0.6]], reference=2.0, dt=0.01, duration=500.0,
                        state_resolution="auto", name="example1")


def test_network_in_code_is_example1_bit_for_bit():
    net = example1_in_code()
    toml = pyfc.load_scenario("example1")
    assert net.scenario.source == "<code>"
    # the same configuration as the parser makes (state_resolution "auto" resolved the same way)
    assert net.scenario.resolution_auto and toml.resolution_auto
    assert c_configs(net.scenario) == c_configs(toml)
    assert canon(net.graph) == canon(toml.graph) and canon(net.scenario.plant) == canon(toml.plant)
    # and the same run, to the last bit, in both loops and both arithmetics
    same_run(pyfc.simulate(net), sim_simulate(toml))
    same_run(pyfc.simulate(net, duration=30.0, loop="python"), pyfc.simulate(toml, duration=30.0, loop="c"))
    same_run(pyfc.simulate(net, duration=30.0, real="float32"), pyfc.simulate(toml, duration=30.0, real="float32"))


def test_network_steps_are_simulates_ticks():
    net = pyfc.Network.from_scenario("example1")
    ref = pyfc.simulate("example1", duration=10.0)
    for k in range(1000):
        tick = net.step()
        assert tick.t == k * 0.01
        assert tick.qu.tobytes() == ref.qu[k].tobytes() and tick.u.tobytes() == ref.u[k].tobytes()
        assert tick.x.tobytes() == ref.x[k + 1].tobytes()
    assert net.tick == 1000 and net.t == pytest.approx(10.0)
    assert net.controllers.lam().tobytes() == ref.lam[-1].tobytes()
    net.reset()
    assert net.tick == 0 and net.x.tobytes() == ref.x[0].tobytes()
    assert net.step().x.tobytes() == ref.x[1].tobytes()


def test_one_agent_stepped_by_hand_is_the_networks():
    net = pyfc.Network.from_scenario("example1")
    agents = [net.agent(i) for i in range(net.n_agents)]
    x = net.x.copy()
    yr = net.scenario.reference.derivatives(0.0, net.order)
    tick = net.step()
    for i, a in enumerate(agents):
        nb = net.neighbours(i)
        out = a.step(x[i], x[nb], net.graph.adjacency[i, nb], float(net.graph.pinning[i]), yr, dt=0.01)
        assert out["u"] == tick.u[i] and out["qu"] == tick.qu[i]


def test_network_errors_name_the_part():
    net = example1_in_code()
    cfg, plant = net.configs[0], net.scenario.plant
    with pytest.raises(pyfc.ScenarioError, match="<code>: graph: the graph must be connected"):
        pyfc.Network([[0, 0], [0, 0]], [1, 0], cfg, pyfc.ExamplePlant("example1", 2, 0, 0), x0=0.5)
    with pytest.raises(pyfc.ScenarioError, match="one AgentConfig, or a list of 3"):
        pyfc.Network(net.graph.adjacency, [1, 0, 0], [cfg, cfg], plant, x0=0.5)
    with pytest.raises(pyfc.ScenarioError, match="plant: built for 3 agents, the graph has 2"):
        pyfc.Network([[0, 1], [1, 0]], [1, 0], cfg, plant, x0=0.5)
    with pytest.raises(pyfc.ScenarioError, match="x0: give one number"):
        pyfc.Network(net.graph.adjacency, [1, 0, 0], cfg, plant, x0=[1, 2, 3])
    with pytest.raises(pyfc.ScenarioError, match=r"<code>: controller.m \(agent 1\)"):
        pyfc.Network(net.graph.adjacency, [1, 0, 0], dataclasses.replace(cfg, m=-1.0), plant, x0=0.5)
    fine = dataclasses.replace(cfg, quantizer=pyfc.QuantizerSpec("hysteresis", u_min=1e-6, delta=0.001))
    with pytest.raises(pyfc.ScenarioError, match=r"<code>: quantizer.delta: agent \d sends \|u\| = .* at t = 0"):
        pyfc.Network(net.graph.adjacency, [1, 0, 0], fine, plant, x0=0.5, reference=2.0)
    no_horizon = pyfc.Network(net.graph.adjacency, [1, 0, 0], cfg, plant, x0=0.5, reference=1.0)
    with pytest.raises(ValueError, match="no default horizon"):
        pyfc.simulate(no_horizon)
    assert pyfc.simulate(no_horizon, duration=1.0).steps == 100


# ---------------------------------------------------------------- simulate

def test_simulate_takes_names_and_quantizers():
    r = pyfc.simulate("example1", duration=5.0, quantizer="log")
    assert isinstance(r, pyfc.Result) and r.quantizer == "log" and r.steps == 500
    assert r.x.shape == (501, 3, 2) and r.metrics()["bounded"]
    same_run(r, sim_simulate(scenario_mod.load("example1"), quantizer="log", duration=5.0))


# ---------------------------------------------------------------- the surface

def test_all_names_exist_and_are_typed():
    assert len(set(pyfc.__all__)) == len(pyfc.__all__)
    for name in ("load_scenario", "simulate", "Network", "Scenario", "Result", "Agent", "AgentConfig",
                 "Quantizer", "Codec", "Encoding", "FuzzyBasis", "ScenarioError"):
        assert name in pyfc.__all__, name
    for name in pyfc.__all__:
        obj = getattr(pyfc, name)
        assert obj is not None, name
    # every parameter and return of the API's own functions and methods is annotated, and resolves
    for fn in (pyfc.load_scenario, pyfc.simulate, pyfc.Network.__init__, pyfc.Network.from_scenario,
               pyfc.Network.step, pyfc.Network.agent, pyfc.Network.reset, pyfc.Network.simulate,
               pyfc.Agent.step, pyfc.Agent.eval, pyfc.Agent.__init__, pyfc.Controllers.step, pyfc.Quantizer.__init__,
               pyfc.Quantizer.step, pyfc.Quantizer.run, pyfc.Codec.__init__, pyfc.Codec.state, pyfc.Codec.decode,
               pyfc.Result.metrics):
        sig = inspect.signature(fn)
        hints = typing.get_type_hints(fn)
        for p in sig.parameters.values():
            if p.name != "self" and p.kind not in (p.VAR_KEYWORD, p.VAR_POSITIONAL):
                assert p.name in hints, f"{fn.__qualname__}({p.name}) has no type hint"
        assert "return" in hints, f"{fn.__qualname__} has no return type"


def test_py_typed_is_installed():
    assert (resources.files("pyfc") / "py.typed").is_file()


def test_readme_library_example_runs():
    readme = (pathlib.Path(__file__).resolve().parent.parent / "README.md").read_text()
    section = readme.split("## As a library", 1)[1].split("\n## ", 1)[0]
    code = section.split("```python\n", 1)[1].split("```", 1)[0]
    assert len(code.strip().splitlines()) <= 12
    env: dict = {}
    exec(compile(code, "README.md", "exec"), env)
    assert env["result"].x.shape == (50001, 3, 2) and env["m"]["bounded"]
    assert env["tick"].x.shape == (3, 2)


def test_to_dataframe_without_pandas_says_how_to_install(monkeypatch):
    r = pyfc.simulate("example1", duration=0.05)
    monkeypatch.setitem(__import__("sys").modules, "pandas", None)  # import pandas raises ImportError
    with pytest.raises(ImportError, match=r"needs pandas: pip install 'pyfc\[pandas\]'"):
        r.to_dataframe()


@pytest.mark.parametrize("record_every", [1, 7])
def test_to_dataframe_holds_the_record(record_every):
    pd = pytest.importorskip("pandas")
    r = pyfc.simulate("example1", duration=1.0, record_every=record_every)
    df = r.to_dataframe()
    assert isinstance(df, pd.DataFrame) and df.index.names == ["t", "agent"]
    assert list(df.columns) == ["x1", "x2", "yr", "lambda1", "lambda2", "u", "qu"]
    for i in range(3):
        one = df.xs(i + 1, level="agent")
        on_states = one.loc[r.t]
        assert on_states["x1"].to_numpy().tobytes() == r.x[:, i, 0].tobytes()
        assert on_states["lambda2"].to_numpy().tobytes() == r.lam[:, i, 1].tobytes()
        assert one.loc[r.t_u, "qu"].to_numpy().tobytes() == r.qu[:, i].tobytes()
    assert np.isnan(df.loc[(r.t[-1], 1), "u"])


def test_import_pyfc_leaves_python_can_until_the_codec_is_used():
    import subprocess
    import sys
    code = ("import sys, pyfc; assert 'can' not in sys.modules; "
            "from pyfc import Codec; assert 'can' in sys.modules and Codec.__module__ == 'pyfc.can.codec'")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, cwd="/")
    assert proc.returncode == 0, proc.stderr
