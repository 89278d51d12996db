"""Scenarios: TOML files describing a network, its plants, controllers and run.

Per-agent values may be given once for all agents, per step (a list of n), or
per agent (a list of N lists). Every error names the offending key.
"""
from __future__ import annotations

import dataclasses
import difflib
import math
import pathlib
import tomllib
from importlib import resources

import numpy as np

from ._arrays import as_real
from .agent import KERNELS, AgentConfig, QuantizerSpec
from .expr import ExpressionError, compile_expression
from .fuzzy import FuzzyBasis
from .graph import Graph
from .plants import ExamplePlant, StrictFeedbackPlant
from .reference_signal import Reference


class ScenarioError(ValueError):
    """A scenario file is invalid; the message names the key."""


@dataclasses.dataclass
class Scenario:
    name: str
    description: str
    graph: Graph
    configs: list[AgentConfig]
    plant: object
    reference: Reference
    x0: np.ndarray
    duration: float
    dt: float
    substeps: int
    paper: dict
    source: str
    resolution_auto: bool = False  # state_resolution = "auto": set by the deployment (deployed())
    can: object = None  # pyfc.can.encoding.Encoding: how states and the reference travel as frames

    def __post_init__(self):
        if self.can is None:
            from .can.encoding import DEFAULT
            self.can = DEFAULT

    @property
    def n_agents(self) -> int:
        return self.graph.n_agents

    @property
    def order(self) -> int:
        return int(self.configs[0].order)

    def deployment_resolution(self, real: str = "float64", state_lsb: float | None = None) -> float:
        """The rounding bound of the x_1 values an agent receives in a deployment: the arithmetic's
        unit roundoff at the scenario's state scale, plus half an lsb of the CAN encoding of x_1."""
        if real not in UNIT_ROUNDOFF:
            raise ValueError(f"real must be one of {', '.join(UNIT_ROUNDOFF)}, got {real!r}")
        ref = self.reference
        scale = max(1.0, float(np.max(np.abs(self.x0[:, 0]))), abs(ref.offset) + abs(ref.amplitude))
        return UNIT_ROUNDOFF[real] * scale + (0.5 * float(state_lsb) if state_lsb else 0.0)

    def deployed(self, real: str = "float64", state_lsb: float | None = None) -> "Scenario":
        """The scenario with state_resolution = "auto" set for this deployment (others unchanged)."""
        if not self.resolution_auto:
            return self
        r = self.deployment_resolution(real, state_lsb)
        return dataclasses.replace(self, configs=[dataclasses.replace(c, state_resolution=r) for c in self.configs])

    def with_quantizer(self, kind: str) -> "Scenario":
        cfgs = [dataclasses.replace(c, quantizer=dataclasses.replace(c.quantizer, kind=kind)) for c in self.configs]
        return dataclasses.replace(self, configs=cfgs)


def shipped() -> list[str]:
    return sorted(p.name[:-5] for p in resources.files("pyfc.scenarios").iterdir() if p.name.endswith(".toml"))


def load(name_or_path: str) -> Scenario:
    """A shipped scenario by name (``example1``) or a TOML file by path."""
    if not isinstance(name_or_path, (str, pathlib.PurePath)):
        raise ScenarioError(f"a scenario is a shipped name or a path to a TOML file, got {name_or_path!r}")
    path = pathlib.Path(name_or_path)
    if path.suffix == ".toml" or path.exists():
        if path.is_dir():
            raise ScenarioError(f"{name_or_path}: is a directory, not a scenario file (a TOML file or a shipped "
                                f"name: {', '.join(shipped())})")
        if not path.is_file():
            raise ScenarioError(f"scenario file {str(name_or_path)!r} not found")
        source = str(path)
        try:
            raw = path.read_bytes()
        except OSError as exc:
            raise ScenarioError(f"{source}: cannot read: {exc.strerror or exc}") from None
    else:
        res = resources.files("pyfc.scenarios") / f"{name_or_path}.toml"
        if not res.is_file():
            raise ScenarioError(f"no scenario named {name_or_path!r}; shipped: {', '.join(shipped())}")
        raw, source = res.read_bytes(), f"pyfc/scenarios/{name_or_path}.toml"
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = raw[:exc.start].count(b"\n") + 1
        raise ScenarioError(f"{source}: not UTF-8 text (byte 0x{raw[exc.start]:02x} on line {line}); "
                            f"a scenario is a UTF-8 TOML file") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{source}: not valid TOML: {exc}") from None
    return parse(data, source)


# ------------------------------------------------------------------ parsing

class _Table:
    def __init__(self, data: dict, prefix: str, source: str):
        if not isinstance(data, dict):
            raise ScenarioError(f"{source}: [{prefix}] must be a table")
        self.data, self.prefix, self.source = data, prefix, source
        self.used: set[str] = set()

    def key(self, k: str) -> str:
        return f"{self.prefix}.{k}" if self.prefix else k

    def fail(self, k: str, msg: str):
        raise ScenarioError(f"{self.source}: {self.key(k)}: {msg}")

    def get(self, k: str, default=..., kind=None):
        self.used.add(k)
        if k not in self.data:
            if default is ...:
                self.fail(k, "missing (required)")
            return default
        v = self.data[k]
        if kind is float:
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                self.fail(k, f"must be a finite number, got {v!r}")
            return float(v)
        if kind is int:
            if isinstance(v, bool) or not isinstance(v, int):
                self.fail(k, f"must be an integer, got {v!r}")
            return v
        if kind is str and not isinstance(v, str):
            self.fail(k, f"must be a string, got {v!r}")
        return v

    def sub(self, k: str, required=True) -> "_Table | None":
        self.used.add(k)
        if k not in self.data:
            if required:
                self.fail(k, "missing table (required)")
            return None
        return _Table(self.data[k], self.key(k), self.source)

    def done(self, allowed=None):
        """Every key was read (or is in `allowed`); else the first unknown one, with the near miss."""
        known = self.used | set(allowed or ())
        extra = sorted(set(self.data) - known)
        if extra:
            k = extra[0]
            what = "unknown table" if isinstance(self.data[k], dict) else "unknown key"
            near = difflib.get_close_matches(k, sorted(known), n=1, cutoff=0.6)
            hint = f" (did you mean {near[0]}?)" if near else f" (allowed: {', '.join(sorted(known))})"
            self.fail(k, what + hint)

    def array(self, k: str, default=...):
        v = self.get(k, default)
        if v is default and default is not ...:  # absent: None stays None, a number becomes an array
            return None if v is None else np.asarray(v, dtype=np.float64)
        try:
            arr = as_real(v, k).astype(np.float64)
        except TypeError as exc:
            got = str(exc).split(", got ", 1)[-1] if ", got " in str(exc) else repr(v)[:40]
            self.fail(k, f"must be a number or a (nested) list of numbers, got {got}")
        if not np.all(np.isfinite(arr)):
            self.fail(k, "must be finite")
        return arr

    def per_agent(self, k: str, N: int, n: int | None, default=...):
        """A value broadcast to (N,) if n is None else (N, n)."""
        arr = self.array(k, default)
        if arr is None:
            return None
        if n is None:
            if arr.ndim == 0:
                return np.full(N, float(arr))
            if arr.shape == (N,):
                return arr
            self.fail(k, f"give one number or a list of {N} (one per agent), got shape {arr.shape}")
        if arr.ndim == 0:
            return np.full((N, n), float(arr))
        if arr.shape == (n,):
            return np.tile(arr, (N, 1))
        if arr.shape == (N, n):
            return arr
        self.fail(k, f"give one number, a list of {n} (one per step) or {N} lists of {n} (per agent), "
                     f"got shape {arr.shape}")


def _programs(exprs, n: int, key: str, source: str) -> list:
    """Per-state expressions in t and x1..xn, compiled for the C core (pyfc/expr.py)."""
    out = []
    for k, e in enumerate(exprs):
        try:
            out.append(compile_expression(e, n))
        except ExpressionError as exc:
            raise ScenarioError(f"{source}: {key}[{k}]: {exc}") from None
    return out


# the unit roundoff of each arithmetic the controller may run in
UNIT_ROUNDOFF = {"float64": 2.0**-53, "float32": 2.0**-24}

# controller.design: the value each design gives the keys it sets (explicit keys override)
DESIGNS = {
    # the paper as printed: exact odd root, nothing bounded
    "literal": dict(phi_max=0.0, state_resolution=0.0, root_slope_eps=0.0, gain_bound=0.0, theta_max=0.0),
    # exact root and the soft cap on varphi that keeps the paper's horizon (the earlier default)
    "capped": dict(phi_max=10.0, state_resolution=0.0, root_slope_eps=0.0, gain_bound=0.0, theta_max=0.0),
    # bounded for all time in a sampled, finite-resolution loop (docs/regularisation.md)
    "robust": dict(phi_max=3.0, state_resolution="auto", root_slope_eps=1e-5, gain_bound=0.5, theta_max=10.0),
}


# the C core's verdict on an agent, mapped back to the scenario key it came from
_STATUS_KEY = {
    "FC_E_AGENT_POWER": "powers", "FC_E_AGENT_C": "c", "FC_E_AGENT_M": "m", "FC_E_AGENT_P": "p",
    "FC_E_AGENT_GAMMA": "gamma", "FC_E_AGENT_CHI": "chi", "FC_E_AGENT_ETA": "eta",
    "FC_E_AGENT_EPS_BAR": "eps_bar", "FC_E_AGENT_KAPPA": "kappa", "FC_E_AGENT_DELTA": "delta",
    "FC_E_AGENT_ROOT_EPS": "root_eps", "FC_E_AGENT_PHI_MAX": "phi_max", "FC_E_AGENT_KERNEL": "kernel", "FC_E_AGENT_LAMBDA0": "lambda0",
    "FC_E_AGENT_THETA0": "fuzzy.theta0", "FC_E_AGENT_SLOTS": "order", "FC_E_AGENT_RESOLUTION": "state_resolution",
    "FC_E_AGENT_GAIN_BOUND": "gain_bound", "FC_E_AGENT_THETA_MAX": "theta_max", "FC_E_AGENT_SLOPE_EPS": "root_slope_eps",
}


def _check_agent(cfg: AgentConfig, weights: np.ndarray, mu: float, dt: float, i: int, table: "_Table",
                 source: str) -> None:
    """The C core's init on the agent, and its gain bound at the scenario's dt with every link alive."""
    from ._core import ffi, lib
    from ._status import message, name
    from .agent import _fill_config

    try:
        c = _fill_config(cfg, len(weights))
    except (ValueError, TypeError) as exc:
        raise ScenarioError(f"{source}: controller (agent {i + 1}): {exc}") from None
    a = ffi.new("fc_agent *")
    st = lib.fc_agent_init(a, c)
    if st == lib.FC_OK:
        w = np.ascontiguousarray(weights, dtype=np.float64)
        st = lib.fc_agent_lambda_max(a, ffi.from_buffer("fc_real[]", w), float(mu), float(dt),
                                     ffi.new("fc_real[]", lib.FC_MAX_ORDER))
    if st != lib.FC_OK:
        key = "gain_bound" if name(st) == "FC_E_GAIN_BOUND_DT" else _STATUS_KEY.get(name(st))
        where = table.key(key) if key else "quantizer" if name(st).startswith("FC_E_QUANT") else "controller"
        raise ScenarioError(f"{source}: {where} (agent {i + 1}): {message(st)}")


# the top level's keys: an unknown one is named before a missing table is (a typo, [simulaton])
TOP_KEYS = ("name", "description", "graph", "simulation", "reference", "controller", "quantizer", "plant", "can",
            "paper")


def _u_max(u_min: float, delta: float) -> float | None:
    """The top level of the scenario's quantizer (FC_QUANT_MAX_LEVELS levels), None if the C core refuses it."""
    from .quantizer import Quantizer
    try:
        return Quantizer("log", u_min, delta=delta).u_max
    except ValueError:
        return None


def _bisect(ok, lo: float, hi: float, log: bool = False) -> tuple[float, float]:
    """(a, b), ok(a) and not ok(b), a monotone predicate's boundary to ~1e-4 relative."""
    for _ in range(80):
        mid = math.sqrt(lo * hi) if log else 0.5 * (lo + hi)
        lo, hi = (mid, hi) if ok(mid) else (lo, mid)
        if abs(hi - lo) <= 1e-4 * abs(lo):
            break
    return lo, hi


def _check_levels(u_min: float, delta: float, qt: "_Table") -> None:
    """The code book must exist in double: u_max = rho^(1-L) u_min / (1 - delta) finite, levels increasing."""
    from .quantizer import MAX_LEVELS
    if u_min < 2 * 2.2250738585072014e-308:
        qt.fail("u_min", f"must be >= 2 x the smallest normal double, 4.45e-308 (got {u_min:g})")
    if _u_max(u_min, delta) is not None:
        return
    if _u_max(u_min, 1e-12) is None:  # no delta helps: u_min itself is too large
        top = _bisect(lambda u: _u_max(u, delta) is not None, 4.5e-308, u_min, log=True)[0]
        qt.fail("u_min", f"the top level of {MAX_LEVELS} levels overflows a double at delta = {delta:g}: "
                         f"allowed u_min <= {top:.3g} (got {u_min:g})")
    top = _bisect(lambda d: _u_max(u_min, d) is not None, 1e-12, delta)[0]
    qt.fail("delta", f"the top level of {MAX_LEVELS} levels overflows a double at u_min = {u_min:g}: "
                     f"allowed delta in (0, {top:.4g}] (got {delta:g})")


def _check_first_control(configs, graph: Graph, x0: np.ndarray, reference: Reference, qt: "_Table") -> None:
    """Each agent's control at t = 0 must lie within the quantizer's top level: else the run stops at
    its first tick with FC_E_QUANT_RANGE, which reads like a divergence."""
    from .agent import Agent
    from .quantizer import MAX_LEVELS
    q = configs[0].quantizer
    u_max = _u_max(q.u_min, q.delta)
    n = configs[0].order
    yr = reference.derivatives(0.0, n)
    for i, cfg in enumerate(configs):
        nb = graph.neighbours(i)
        try:
            free = dataclasses.replace(cfg, quantizer=dataclasses.replace(cfg.quantizer, kind="none"))
            u0 = abs(Agent(free, len(nb)).eval(x0[i], x0[nb], graph.adjacency[i, nb], float(graph.pinning[i]),
                                                yr)["u"])
        except (ValueError, TypeError):  # the run will say what is wrong
            continue
        if not (u0 > u_max):
            continue
        span = u_max / q.u_min
        need_u = q.u_min * u0 / u_max
        where = f"agent {i + 1} sends |u| = {u0:.3g} at t = 0, above the top level u_max = {u_max:.3g}"
        if span < 10:  # the levels are too fine to climb out of u_min's decade
            lo = _bisect(lambda d: not ((_u_max(q.u_min, d) or math.inf) >= u0), q.delta, 1 - 1e-12)[1]
            qt.fail("delta", f"{where} ({MAX_LEVELS} levels at delta = {q.delta:g} span x{span:.3g} above u_min): "
                             f"allowed delta >= {lo:.3g} at u_min = {q.u_min:g}, or u_min >= {need_u:.3g} "
                             f"(got {q.delta:g})")
        qt.fail("u_min", f"{where} (u_min x {span:.3g} at delta = {q.delta:g}): allowed u_min >= {need_u:.3g} "
                         f"at this delta (got {q.u_min:g})")


def _gain_bound_met(cfg: AgentConfig, weights: np.ndarray, mu: float, dt: float) -> bool:
    from ._core import ffi, lib
    from .agent import _fill_config
    a = ffi.new("fc_agent *")
    if lib.fc_agent_init(a, _fill_config(cfg, len(weights))) != lib.FC_OK:
        return True  # init's own verdict is load()'s business
    w = np.ascontiguousarray(weights, dtype=np.float64)
    return lib.fc_agent_lambda_max(a, ffi.from_buffer("fc_real[]", w), float(mu), float(dt),
                                   ffi.new("fc_real[]", lib.FC_MAX_ORDER)) != lib.FC_E_GAIN_BOUND_DT


def check_period(sc: Scenario, dt: float, what: str = "dt") -> None:
    """ValueError naming `what` if the control period dt is not a finite number in (0, inf) or if some
    agent's sampled-loop gain bound cannot be met at it (the check load() makes at the scenario's dt)."""
    if isinstance(dt, bool) or not isinstance(dt, (int, float, np.floating, np.integer)) \
            or not (math.isfinite(dt) and dt > 0):
        raise ValueError(f"{what}: must be a finite number > 0, got {dt!r}")
    dt = float(dt)
    g = sc.graph
    for i, cfg in enumerate(sc.configs):
        nb = g.neighbours(i)
        args = (cfg, g.adjacency[i, nb], float(g.pinning[i]))
        if not _gain_bound_met(*args, dt):
            top = _bisect(lambda h: _gain_bound_met(*args, h), min(sc.dt, dt), dt, log=True)[0] \
                if _gain_bound_met(*args, min(sc.dt, dt)) else None
            allowed = f"allowed dt <= {top:.3g} s" if top else "lower phi_max or the gains"
            raise ValueError(f"{what}: agent {i + 1}'s sampled-loop gain bound cannot be met at dt = {dt:g} s "
                             f"even with lambda = 0: {allowed} (got {dt:g})")


def ticks(duration: float, dt: float, what: str = "duration") -> int:
    """round(duration / dt) as an int >= 1, or ValueError (a ratio too large to count is one too)."""
    r = duration / dt
    if not (math.isfinite(r) and r < 2.0**62):
        raise ValueError(f"{what}: {duration:g} s at dt = {dt:g} s is more ticks than can be counted")
    steps = int(round(r))
    if steps < 1:
        raise ValueError(f"duration ({duration} s) must be at least one control period dt ({dt} s)")
    return steps


def parse(data: dict, source: str) -> Scenario:
    top = _Table(data, "", source)
    top.done(TOP_KEYS)
    name = top.get("name", kind=str)
    description = top.get("description", "", kind=str)

    g = top.sub("graph")
    adjacency, pinning = g.get("adjacency"), g.get("pinning")  # a missing key: its own error, not wrapped below
    try:
        graph = Graph(adjacency, pinning)
    except (ValueError, TypeError) as exc:
        head, _, rest = str(exc).partition(" ")
        if head in ("adjacency", "pinning"):  # the message starts with the key it is about
            raise ScenarioError(f"{source}: {g.key(head)}: {rest}") from None
        raise ScenarioError(f"{source}: graph: {exc}") from None
    g.done()
    N = graph.n_agents

    sim = top.sub("simulation")
    duration = sim.get("duration", kind=float)
    dt = sim.get("dt", kind=float)
    substeps = sim.get("substeps", 1, kind=int)
    if duration <= 0:
        sim.fail("duration", "must be > 0")
    if dt <= 0 or dt > duration:
        sim.fail("dt", f"must lie in (0, duration], got {dt}")
    if substeps < 1:
        sim.fail("substeps", "must be >= 1")
    sim.done()

    r = top.sub("reference")
    reference = Reference(r.get("offset", 0.0, kind=float), r.get("amplitude", 0.0, kind=float),
                          r.get("omega", 0.0, kind=float), r.get("phase", 0.0, kind=float))
    r.done()

    c = top.sub("controller")
    n = c.get("order", kind=int)
    if not 1 <= n <= 4:
        c.fail("order", "must be in 1..4")
    powers = c.get("powers", [3] * (n - 1))
    if not isinstance(powers, list) or len(powers) != n - 1 or not all(
            isinstance(p, int) and not isinstance(p, bool) and 1 <= p <= 9 and p % 2 for p in powers):
        c.fail("powers", f"must list {n - 1} positive odd integers (p_1..p_{{n-1}})")
    gains = {k: c.per_agent(k, N, n) for k in ("c",)}
    per_step = {k: c.per_agent(k, N, n, default) for k, default in
                (("gamma", 1.0), ("chi", 0.01), ("eta", 1.0), ("eps_bar", 0.01), ("lambda0", 0.0))}
    gamma_nb = c.per_agent("gamma_nb", N, n, None)
    m = c.per_agent("m", N, None)
    p = c.per_agent("p", N, None)
    kappa = c.get("kappa", 0.01, kind=float)
    design = c.get("design", "robust", kind=str)
    if design not in DESIGNS:
        c.fail("design", f"must be one of {', '.join(DESIGNS)}, got {design!r}")
    preset = DESIGNS[design]
    root_mode = c.get("root_mode", "exact", kind=str)
    root_eps = c.get("root_eps", 1e-3, kind=float)
    phi_max = c.get("phi_max", preset["phi_max"], kind=float)
    if phi_max < 0:
        c.fail("phi_max", "must be >= 0 (0: no cap)")
    resolution = c.get("state_resolution", preset["state_resolution"])
    resolution_auto = resolution == "auto"
    if not resolution_auto and (isinstance(resolution, bool) or not isinstance(resolution, (int, float))
                                or not math.isfinite(resolution) or resolution < 0):
        c.fail("state_resolution", f"must be \"auto\" or a finite number >= 0 (0: exact states), got {resolution!r}")
    bounds = {}
    for key in ("root_slope_eps", "gain_bound", "theta_max"):
        bounds[key] = c.get(key, preset[key], kind=float)
        if bounds[key] < 0:
            c.fail(key, "must be >= 0 (0: off)")
    if root_mode not in ("smooth", "exact"):
        c.fail("root_mode", f"must be 'smooth' or 'exact', got {root_mode!r}")
    kernel = c.get("kernel", "auto", kind=str)
    if kernel not in KERNELS:
        c.fail("kernel", f"must be one of {', '.join(sorted(KERNELS))}, got {kernel!r}")
    fz = c.sub("fuzzy", required=False)
    fls = [None] * n
    theta0 = [0.0] * n
    if fz is not None:
        steps = fz.get("steps")
        if not isinstance(steps, list) or not all(isinstance(s, int) and not isinstance(s, bool) and 1 <= s <= n for s in steps):
            fz.fail("steps", f"must list steps in 1..{n} that carry a fuzzy basis")
        centres = fz.array("centres")
        if centres.ndim != 1 or centres.size < 1:
            fz.fail("centres", "must be a non-empty list of rule centres")
        sigma = fz.get("sigma", kind=float)
        if sigma <= 0:
            fz.fail("sigma", "must be > 0")
        t0 = fz.get("theta0", 0.0, kind=float)
        for s in steps:
            try:
                fls[s - 1] = FuzzyBasis.grid(centres, sigma, s)
            except ValueError as exc:
                fz.fail("centres", str(exc))
            theta0[s - 1] = t0
        fz.done()
    c.done()

    qt = top.sub("quantizer")
    qspec = dict(kind=qt.get("kind", "hysteresis", kind=str), u_min=qt.get("u_min", kind=float),
                 delta=qt.get("delta", kind=float), reading=qt.get("reading", "relay", kind=str))
    if qspec["kind"] not in ("hysteresis", "log", "none"):
        qt.fail("kind", f"must be hysteresis, log or none, got {qspec['kind']!r}")
    if qspec["reading"] not in ("relay", "literal"):
        qt.fail("reading", f"must be relay or literal, got {qspec['reading']!r}")
    if not (qspec["u_min"] > 0):
        qt.fail("u_min", "must be > 0")
    if not (0 < qspec["delta"] < 1):
        qt.fail("delta", "must lie in (0, 1)")
    qt.done()
    _check_levels(qspec["u_min"], qspec["delta"], qt)

    pl = top.sub("plant")
    model = pl.get("model", kind=str)
    x0 = pl.per_agent("initial_state", N, n)
    if model in ExamplePlant.KINDS:
        plant = ExamplePlant(model, N, pl.get("disturbance_amplitude", 0.0, kind=float),
                             pl.get("disturbance_omega", 0.0, kind=float))
        if plant.order != n:
            pl.fail("model", f"{model} has order {plant.order} but controller.order is {n}")
    elif model == "strict-feedback":
        f_expr = pl.get("f", ["0"] * n)
        d_expr = pl.get("d", ["0"] * n)
        for key, ex in (("f", f_expr), ("d", d_expr)):
            if not isinstance(ex, list) or len(ex) != n:
                pl.fail(key, f"must list {n} expressions, one per state")
        try:
            plant = StrictFeedbackPlant.from_expressions(n, powers, _programs(f_expr, n, pl.key("f"), source),
                                                         _programs(d_expr, n, pl.key("d"), source), N)
        except ExpressionError as exc:  # a rule of the C core (fc_expr_init): "f[k]: ..."
            raise ScenarioError(f"{source}: {pl.key(str(exc))}") from None
    else:
        pl.fail("model", f"must be example1, example2 or strict-feedback, got {model!r}")
    pl.done()

    from .can.encoding import parse_table
    can_encoding = parse_table(top.sub("can", required=False), n)

    paper = top.get("paper", {})
    if not isinstance(paper, dict):
        top.fail("paper", "must be a table")
    for k, v in paper.items():
        if not (isinstance(v, list) and len(v) == N and all(isinstance(j, int) and not isinstance(j, bool) for j in v)):
            raise ScenarioError(f"{source}: paper.{k}: must list {N} integers (one jump count per agent)")
    top.done()

    configs = []
    for i in range(N):
        cfg = AgentConfig(order=n, c=gains["c"][i], m=float(m[i]), p=float(p[i]), powers=list(powers),
                          gamma=per_step["gamma"][i], gamma_nb=None if gamma_nb is None else gamma_nb[i],
                          chi=per_step["chi"][i], eta=per_step["eta"][i], eps_bar=per_step["eps_bar"][i],
                          kappa=kappa, fls=fls, theta0=theta0, lambda0=per_step["lambda0"][i],
                          root_mode=root_mode, root_eps=root_eps, phi_max=phi_max, kernel=kernel,
                          state_resolution=0.0 if resolution_auto else float(resolution), **bounds,
                          quantizer=QuantizerSpec(**qspec))
        nb = graph.neighbours(i)
        _check_agent(cfg, graph.adjacency[i, nb], float(graph.pinning[i]), dt, i, c, source)
        configs.append(cfg)
    _check_first_control(configs, graph, x0, reference, qt)
    sc = Scenario(name, description, graph, configs, plant, reference, x0, duration, dt, substeps, paper, source,
                  resolution_auto, can_encoding)
    return sc.deployed()  # the default deployment: double precision, exact states
