"""pyfc's public Python API: load or build a network, simulate it, or step it tick by tick.

Everything here wraps the classes the CLI uses (:mod:`pyfc.scenario`, :mod:`pyfc.sim`,
:mod:`pyfc.network`, :mod:`pyfc.agent`), so a run from code is the same run, bit for bit,
as ``pyfc run``::

    import pyfc

    sc = pyfc.load_scenario("example1")          # a shipped name, a TOML path or a dict
    result = pyfc.simulate(sc, duration=100.0, quantizer="log")
    print(result.metrics()["agents"][0]["tail_max_abs_error"])

A network without any TOML file: a graph, one :class:`AgentConfig` per agent (or one for
all), a plant and the initial states (:class:`Network`).
"""
from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Mapping, Sequence
from typing import Any, NamedTuple, Union

import numpy as np
from numpy.typing import ArrayLike

from . import scenario as _scenario
from .agent import Agent, AgentConfig
from .graph import Graph
from .network import Controllers
from .plants import ExamplePlant, StrictFeedbackPlant
from .record import Result
from .reference_signal import Reference
from .scenario import Scenario, ScenarioError

__all__ = ["load_scenario", "simulate", "Network", "Tick", "ScenarioSource"]

#: What :func:`load_scenario` accepts: a shipped name, a path to a TOML file, or the TOML's tables as a dict.
ScenarioSource = Union[str, "os.PathLike[str]", Mapping[str, Any]]

DICT_SOURCE = "<dict>"  # the name a dict-given scenario's errors start with
CODE_SOURCE = "<code>"  # ... and a Network built in code


def _plain(value: Any) -> Any:
    """A dict scenario as tomllib would give it: Mappings as dicts, tuples and arrays as lists."""
    if isinstance(value, Mapping):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return _plain(value.tolist())
    if isinstance(value, np.generic):
        return value.item()
    return value


def load_scenario(source: ScenarioSource, *, name: str = DICT_SOURCE) -> Scenario:
    """A scenario from a shipped name (``"example1"``), a path to a TOML file, or a dict.

    The dict has the TOML file's structure (``{"name": ..., "graph": {"adjacency": ...}, ...}``,
    what :func:`tomllib.load` returns) and goes through the same parser, with the same
    validation and the same error messages (:class:`ScenarioError`, naming the key), each
    starting with `name` (default ``"<dict>"``) where a file's start with its path.
    """
    if isinstance(source, Scenario):
        return source
    if isinstance(source, Mapping):
        return _scenario.parse(_plain(source), name)
    if isinstance(source, (str, os.PathLike)):
        return _scenario.load(os.fspath(source))
    raise ScenarioError(f"a scenario is a shipped name, a path to a TOML file or a dict, got {source!r}")


class Tick(NamedTuple):
    """One tick of :meth:`Network.step`: the controls computed at time t on the states sampled
    then, and the states after the plant was held at q(u) for one control period."""

    t: float  #: the tick's time, s (the sampling instant)
    u: np.ndarray  #: (N,) the controls u_i computed at t
    qu: np.ndarray  #: (N,) the quantized controls q(u_i) the plant is held at
    x: np.ndarray  #: (N, n) the plant's states at t + dt


def _reference(reference: Reference | float) -> Reference:
    if isinstance(reference, Reference):
        return reference
    if isinstance(reference, bool) or not isinstance(reference, (int, float, np.integer, np.floating)):
        raise TypeError(f"reference must be a pyfc.Reference or a number (a constant y_r), got {reference!r}")
    return Reference(offset=float(reference))


def _states(x0: ArrayLike, N: int, n: int) -> np.ndarray:
    """x0 broadcast to (N, n) as a scenario's plant.initial_state is: one number, n values, or N rows."""
    arr = np.array(x0, dtype=np.float64)
    if arr.ndim == 0:
        arr = np.full((N, n), float(arr))
    elif arr.shape == (n,):
        arr = np.tile(arr, (N, 1))
    if arr.shape != (N, n):
        raise ValueError(f"x0: give one number, a list of {n} (one per state) or {N} lists of {n} (per agent), "
                         f"got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError("x0 must be finite (no NaN or Inf)")
    return arr


class Network:
    """A network of agents: the graph, each agent's controller and quantizer, the plant, the leader.

    Built from code (no TOML file)::

        net = pyfc.Network(adjacency, pinning, agents=cfg, plant=pyfc.ExamplePlant("example1", N, 0.02, 0.005),
                           x0=x0, reference=2.0, dt=0.01)

    or from a scenario with :meth:`from_scenario`. Either way it holds a :class:`Scenario`
    (:attr:`scenario`), checked as a scenario file is (the graph, every agent's configuration
    and its sampled-loop gain bound at `dt`, the quantizer's levels and the controls at
    t = 0); errors are :class:`ScenarioError` and start with ``"<code>"``.

    :func:`simulate` runs it; :meth:`step` advances it one tick at a time (the same calls
    in the same order as :func:`simulate`'s loop: the same states, bit for bit).

    Args:
        adjacency: (N, N) symmetric, zero diagonal, non-negative, connected; a_ij > 0 makes
            agents i and j neighbours (agents are indexed from 0 here, numbered from 1 in messages).
        pinning: (N,) the leader's gains mu_i >= 0, at least one > 0.
        agents: one :class:`AgentConfig` for all agents, or a sequence of N (one order for all).
        plant: an :class:`ExamplePlant` or a :class:`StrictFeedbackPlant` of N agents.
        x0: the initial states: one number, n values, or (N, n).
        reference: the leader's y_r, a :class:`Reference` or a constant.
        dt: the control period, s.
        duration: the default horizon of :func:`simulate`, s (None: simulate must be given one).
        substeps: RK4 steps of the plant per control period.
        state_resolution: None keeps each config's; ``"auto"`` sets it from the arithmetic at each
            run (a scenario's ``state_resolution = "auto"``, what the ``robust`` design uses); a
            number sets it for every agent.
        name: the run's name in the results.
        can: the :class:`Encoding` of the states and the reference as CAN frames (default: int16).
    """

    def __init__(self, adjacency: ArrayLike, pinning: ArrayLike, agents: AgentConfig | Sequence[AgentConfig],
                 plant: ExamplePlant | StrictFeedbackPlant, x0: ArrayLike, reference: Reference | float = 0.0, *,
                 dt: float = 0.01, duration: float | None = None, substeps: int = 1,
                 state_resolution: float | str | None = None, name: str = "network", can: Any = None) -> None:
        src = CODE_SOURCE
        try:
            graph = Graph(adjacency, pinning)
        except (ValueError, TypeError) as exc:
            raise ScenarioError(f"{src}: graph: {exc}") from None
        N = graph.n_agents
        configs = [agents] * N if isinstance(agents, AgentConfig) else list(agents)
        if len(configs) != N or not all(isinstance(c, AgentConfig) for c in configs):
            raise ScenarioError(f"{src}: agents: give one AgentConfig, or a list of {N} (one per agent)")
        n = int(configs[0].order)
        if any(int(c.order) != n for c in configs):
            raise ScenarioError(f"{src}: agents: every agent must have the same order, got "
                                f"{sorted({int(c.order) for c in configs})}")
        if len({c.quantizer.kind for c in configs}) != 1:
            raise ScenarioError(f"{src}: agents: every agent must have the same quantizer kind")
        for what, v in (("dt", dt), ("duration", 1.0 if duration is None else duration)):
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not (math.isfinite(v) and v > 0):
                raise ScenarioError(f"{src}: {what}: must be a finite number > 0, got {v!r}")
        if isinstance(substeps, bool) or not isinstance(substeps, int) or substeps < 1:
            raise ScenarioError(f"{src}: substeps: must be an integer >= 1, got {substeps!r}")
        if getattr(plant, "order", None) != n:
            raise ScenarioError(f"{src}: plant: its order {getattr(plant, 'order', None)} is not the agents' {n}")
        if getattr(plant, "n_agents", N) != N:
            raise ScenarioError(f"{src}: plant: built for {plant.n_agents} agents, the graph has {N}")
        auto = state_resolution == "auto"
        if state_resolution is not None and not auto:
            configs = [dataclasses.replace(c, state_resolution=float(state_resolution)) for c in configs]
        elif auto:
            configs = [dataclasses.replace(c, state_resolution=0.0) for c in configs]
        try:
            x = _states(x0, N, n)
            ref = _reference(reference)
        except (ValueError, TypeError) as exc:
            raise ScenarioError(f"{src}: {exc}") from None
        ctable = _scenario._Table({}, "controller", src)
        qtable = _scenario._Table({}, "quantizer", src)
        for i, cfg in enumerate(configs):
            nb = graph.neighbours(i)
            _scenario._check_agent(cfg, graph.adjacency[i, nb], float(graph.pinning[i]), float(dt), i, ctable, src)
        q = configs[0].quantizer
        _scenario._check_levels(float(q.u_min), float(q.delta), qtable)
        _scenario._check_first_control(configs, graph, x, ref, qtable)
        if can is None:
            from .can.encoding import DEFAULT
            can = DEFAULT
        from .can.encoding import check as check_encoding
        try:
            check_encoding(can, n)
        except ValueError as exc:
            raise ScenarioError(f"{src}: can: {exc}") from None
        sc = Scenario(name, "", graph, configs, plant, ref, x, math.nan if duration is None else float(duration),
                      float(dt), substeps, {}, src, auto, can)
        self._init(sc.deployed())

    @classmethod
    def from_scenario(cls, source: ScenarioSource | Scenario) -> "Network":
        """The network of a scenario (anything :func:`load_scenario` takes, or a Scenario)."""
        net = cls.__new__(cls)
        net._init(load_scenario(source))
        return net

    def _init(self, sc: Scenario) -> None:
        self.scenario: Scenario = sc  #: the network as a scenario (what :func:`simulate` runs)
        self.reset()

    # -- what it is
    @property
    def graph(self) -> Graph:
        return self.scenario.graph

    @property
    def configs(self) -> list[AgentConfig]:
        """Each agent's configuration (agent i at index i)."""
        return self.scenario.configs

    @property
    def n_agents(self) -> int:
        return self.scenario.n_agents

    @property
    def order(self) -> int:
        return self.scenario.order

    def agent(self, i: int) -> Agent:
        """A standalone controller for agent i (from 0), with one slot per neighbour: step it yourself
        with :meth:`Agent.step` (its neighbours' states, their weights, its pinning gain)."""
        return Agent(self.configs[i], len(self.graph.neighbours(i)))

    def neighbours(self, i: int) -> np.ndarray:
        """Agent i's neighbours (from 0), in the order of its slots."""
        return self.graph.neighbours(i)

    # -- tick by tick
    def reset(self) -> None:
        """Back to t = 0: the initial states and every controller's initial estimates."""
        sc = self.scenario
        self.controllers: Controllers = Controllers(sc.configs, sc.graph)  #: every agent's fc_agent
        self.x: np.ndarray = np.array(sc.x0, dtype=np.float64)  #: (N, n) the plant's states now
        self.tick: int = 0  #: ticks done

    @property
    def t(self) -> float:
        """The time now, s: tick * dt."""
        return self.tick * self.scenario.dt

    def step(self) -> Tick:
        """One control period: every controller on the states sampled now, then the plant held at q(u)."""
        sc = self.scenario
        t = self.tick * sc.dt
        u, qu = self.controllers.step(self.x, sc.reference.derivatives(t, sc.order), sc.dt)
        x = sc.plant.advance(t, sc.dt, sc.substeps, self.x, qu.astype(np.float64))
        if not np.all(np.isfinite(x)):
            raise FloatingPointError(f"t = {t:.4g} s, plant: the state is no longer finite")
        self.x = x
        self.tick += 1
        return Tick(t, u, qu, x.copy())

    def simulate(self, **kwargs: Any) -> Result:
        """:func:`simulate` of this network (from t = 0, whatever :meth:`step` has done)."""
        return simulate(self, **kwargs)


def simulate(scenario: ScenarioSource | Scenario | Network, *, duration: float | None = None,
             quantizer: str | None = None, dt: float | None = None, real: str = "float64",
             record_every: int = 1, loop: str = "auto") -> Result:
    """Run a scenario or a network from t = 0 and return its :class:`Result`.

    Args:
        scenario: a :class:`Scenario`, a :class:`Network`, or anything :func:`load_scenario` takes.
        duration: the horizon, s (default: the scenario's).
        quantizer: ``"hysteresis"``, ``"log"`` or ``"none"`` for every agent (default: the scenario's).
        dt: the control period, s (default: the scenario's; another must meet the gain bounds).
        real: the controllers' arithmetic, ``"float64"`` or ``"float32"`` (the firmware's).
        record_every: keep every K-th sample (the metrics still use every tick).
        loop: ``"auto"``, ``"c"`` or ``"python"`` (the same result, bit for bit).

    Returns:
        The record (``t``, ``x`` (rows, N, n), ``u``, ``qu``, ``lam``, ``theta``, ``yr``) and
        :meth:`Result.metrics`, the dict ``pyfc run --json`` prints (without its ``real`` and
        ``bus`` entries).
    """
    sc = scenario.scenario if isinstance(scenario, Network) else load_scenario(scenario)
    if duration is None and math.isnan(sc.duration):
        raise ValueError("duration: this network has no default horizon; give simulate(..., duration=SECONDS)")
    from .sim import simulate as _simulate
    return _simulate(sc, quantizer=quantizer, duration=duration, dt=dt, loop=loop, record_every=record_every,
                     real=real)
