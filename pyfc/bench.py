"""``pyfc bench``: how fast the controller step and the closed loop are, all in one run.

Every number is measured in this process on this machine, with ``time.perf_counter``
and the best of several repeats (the least disturbed one). Ways of running a step:

  step_cffi_n{n}       Agent.step from Python: one cffi call per step, plus the wrapper's
                       argument checks and the result dict
  step_cffi_raw_n{n}   lib.fc_agent_step from Python on prepared buffers (the bare cffi call)
  step_c_loop_n{n}     pyfc_speed_agent_steps: K fc_agent_eval calls in one C call
                       (fixed inputs and estimates: every iteration does the same work),
                       with the kernel the scenario gets (the closed form for n = 2, 3, 4)
  step_c_loop_jets_n{n} the same on the jets kernel, for comparison
  step_numpy_ref_n{n}  pyfc.reference.controller.reference_step (pure Python, nested duals)
  floor_n{n}           pyfc_speed_floor: only the exp/tanh/sqrt/cbrt calls one step makes
                       (counts in pyfc/_speed.h), timed alone in C: their throughput
  chain_n{n}           pyfc_speed_chain: the step's calls that wait for one another (a tanh per
                       stage, cbrt roots, the sqrt and divisions between), one after another
                       with the step's own arguments, nothing else: their latency, a lower
                       bound on step_c_loop_n{n}

n = 2, 3, 4 are agent 1 of example1, example2 and order4-ring at their initial states.
The closed-loop ways run Example 1 (3 agents): the C loop of pyfc/_sim.c bare (nothing
recorded), pyfc.sim.simulate as users run it (that C loop, every tick recorded into the
result), simulate(loop="python") (one C network step per tick driven from Python),
pyfc.numpy_loop (pure numpy) and scipy's solve_ivp (RK45, default tolerances like ode45) on
the continuous, unquantized loop; their ns are per control period of 0.01 s simulated.
example1_s is the whole of Example 1 (50,000 ticks) through pyfc.sim.simulate. Ratios named "vs" are speedups (> 1: pyfc's faster path wins);
step_vs_floor is a cost ratio (>= 1): how many times its transcendental floor a step costs.
"""
from __future__ import annotations

import dataclasses
import json
import math
import os
import platform
import time

import numpy as np

from ._core import ffi, lib
from .agent import Agent
from .graph import Graph
from .network import Controllers
from .plants import ExamplePlant
from . import scenario as scenario_mod

STEP_SCENARIOS = {2: "example1", 3: "example2", 4: "order4-ring"}
RATIO_KEYS = ("c_loop_vs_numpy_n2", "c_loop_vs_numpy_n3", "cffi_call_vs_c_loop_n2", "closed_loop_c_vs_scipy",
              "step_vs_floor_n2", "step_vs_floor_n3", "step_vs_floor_n4")
SCALING_SIZES = (3, 64, 256)


def machine() -> str:
    model = ""
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.lower().startswith("model name"):
                    model = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    model = model or platform.processor() or platform.machine()
    return (f"{model}, {os.cpu_count()} CPUs, {platform.system()} {platform.release()} {platform.machine()}, "
            f"Python {platform.python_version()}, numpy {np.__version__}")


def best_time(fn, min_time: float, repeats: int = 5) -> float:
    """Seconds per call of fn(): calls batched to last ~min_time/repeats, the best batch of `repeats`."""
    fn()  # warm up
    t0 = time.perf_counter()
    fn()
    one = max(time.perf_counter() - t0, 1e-7)
    batch = max(1, int(min_time / repeats / one))
    best = math.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(batch):
            fn()
        best = min(best, (time.perf_counter() - t0) / batch)
    return best


# ------------------------------------------------------------------ one agent's step

@dataclasses.dataclass
class StepCase:
    """Agent 1 of a scenario at its initial state: everything each way of stepping needs."""

    name: str
    order: int
    cfg: object
    n_slots: int
    x: np.ndarray
    x_nb: np.ndarray
    a_nb: np.ndarray
    mu: float
    yr: np.ndarray
    dt: float

    @classmethod
    def load(cls, scenario_name: str) -> "StepCase":
        sc = scenario_mod.load(scenario_name)
        nb = sc.graph.neighbours(0)
        x0 = np.asarray(sc.x0, dtype=np.float64)
        return cls(scenario_name, sc.order, sc.configs[0], len(nb), x0[0].copy(), np.ascontiguousarray(x0[nb]),
                   np.ascontiguousarray(sc.graph.adjacency[0, nb]), float(sc.graph.pinning[0]),
                   sc.reference.derivatives(0.0, sc.order), sc.dt)

    def agent(self) -> Agent:
        return Agent(self.cfg, self.n_slots)

    def buffers(self, agent: Agent) -> dict:
        return dict(x=ffi.from_buffer("fc_real[]", self.x), x_nb=ffi.from_buffer("fc_real[]", self.x_nb),
                    a_nb=ffi.from_buffer("fc_real[]", self.a_nb), yr=ffi.from_buffer("fc_real[]", self.yr),
                    work=agent._work_c, work_len=agent._work.size, out=ffi.new("fc_agent_output *"))

    def c_loop(self, agent: Agent, k: int, buf: dict | None = None) -> int:
        """k evaluations in one C call; the status."""
        b = buf or self.buffers(agent)
        return lib.pyfc_speed_agent_steps(agent._a, b["x"], b["x_nb"], b["a_nb"], self.mu, b["yr"], self.dt,
                                          b["work"], b["work_len"], k, b["out"])

    def reference(self):
        """(AgentParams, AgentState) of the pure-Python reference for this agent."""
        from .reference.controller import AgentParams, AgentState

        cfg, n = self.cfg, self.order
        fls = tuple(None if f is None else (f.centres, f.sigmas) for f in (cfg.fls or [None] * n))
        gnb = cfg.per_step("gamma_nb", 1.0) if cfg.gamma_nb is not None else cfg.per_step("gamma", 1.0)
        params = AgentParams(n=n, powers=tuple(cfg.powers or [3] * (n - 1)), c=cfg.per_step("c", 0.0), m=cfg.m,
                             p=cfg.p, gamma=cfg.per_step("gamma", 1.0), gamma_nb=gnb, chi=cfg.per_step("chi", 0.01),
                             eta=cfg.per_step("eta", 1.0), eps_bar=cfg.per_step("eps_bar", 0.01), kappa=cfg.kappa,
                             delta=cfg.quantizer.delta if cfg.delta is None else cfg.delta, fls=fls,
                             root_mode=cfg.root_mode, root_eps=cfg.root_eps, n_slots=self.n_slots,
                             phi_max=cfg.phi_max)
        theta0 = list(cfg.theta0 or [0.0] * n)
        theta = [None if fls[q] is None else np.broadcast_to(np.asarray(theta0[q], dtype=float),
                                                               (fls[q][0].shape[0],)).copy() for q in range(n)]
        theta_nb = [[None if fls[l] is None else theta[l].copy() for l in range(n - 1)] for _ in range(self.n_slots)]
        return params, AgentState(theta, theta_nb, cfg.per_step("lambda0", 0.0).copy())

    def reference_step(self, params, state) -> dict:
        from .reference.controller import reference_step

        return reference_step(params, state, self.x, self.x_nb, self.a_nb, self.mu, self.yr, self.dt)


def time_steps(case: StepCase, min_time: float, with_reference: bool = True,
               reference_min_time: float | None = None) -> dict:
    """ns per step of every way, for one StepCase (the reference with reference_min_time, default min_time)."""
    n = case.order
    out = {}
    agent = case.agent()
    calls = [0]

    def cffi_step():
        agent.step(case.x, case.x_nb, case.a_nb, case.mu, case.yr, case.dt)
        calls[0] += 1
        if calls[0] % 1000 == 0:  # keep the estimates near their initial values
            agent.reset()

    out[f"step_cffi_n{n}"] = best_time(cffi_step, min_time) * 1e9
    agent.reset()
    b = case.buffers(agent)
    a_c, x_c, xnb_c, anb_c, yr_c, w_c, wl, o_c = (agent._a, b["x"], b["x_nb"], b["a_nb"], b["yr"], b["work"],
                                                   b["work_len"], b["out"])
    mu, dt, step = case.mu, case.dt, lib.fc_agent_step

    def raw():
        step(a_c, x_c, xnb_c, anb_c, mu, yr_c, dt, w_c, wl, o_c)
        calls[0] += 1
        if calls[0] % 1000 == 0:
            lib.fc_agent_reset(a_c)

    out[f"step_cffi_raw_n{n}"] = best_time(raw, min_time) * 1e9
    agent.reset()
    K = 2000
    if case.c_loop(agent, 1, b) != lib.FC_OK:
        raise RuntimeError(f"{case.name}: the C loop failed")
    out[f"step_c_loop_n{n}"] = best_time(lambda: case.c_loop(agent, K, b), min_time) / K * 1e9
    a_nb = b["a_nb"]
    out[f"chain_n{n}"] = best_time(lambda: lib.pyfc_speed_chain(agent._a, a_nb, b["out"], K), min_time) / K * 1e9
    if agent.kernel == "closed":
        jets = Agent(dataclasses.replace(case.cfg, kernel="jets"), case.n_slots)
        bj = case.buffers(jets)
        Kj = K // 10
        out[f"step_c_loop_jets_n{n}"] = best_time(lambda: case.c_loop(jets, Kj, bj), min_time) / Kj * 1e9
    if with_reference:
        params, state = case.reference()
        ref_time = min_time if reference_min_time is None else reference_min_time
        out[f"step_numpy_ref_n{n}"] = best_time(lambda: case.reference_step(params, state), ref_time,
                                                repeats=3) * 1e9
    return out


def time_floor(n: int, min_time: float) -> float:
    K = 20000
    return best_time(lambda: lib.pyfc_speed_floor(n, K), min_time) / K * 1e9


# ------------------------------------------------------------------ kernels

def time_kernels(min_time: float) -> dict:
    from .quantizer import rho_from_delta

    out = {}
    # quantizers: fc_quantizer_run over a slow sinusoid sweeping many levels
    u = np.ascontiguousarray(3.0 * np.sin(np.linspace(0.0, 40.0 * np.pi, 20000)))
    y = np.empty_like(u)
    u_c, y_c = ffi.from_buffer("fc_real[]", u), ffi.from_buffer("fc_real[]", y)
    done = ffi.new("size_t *")
    for kind, code in (("hysteresis", lib.FC_QUANT_HYSTERESIS), ("log", lib.FC_QUANT_LOG)):
        cfg = ffi.new("fc_quantizer_config *")
        cfg.kind, cfg.reading, cfg.u_min = code, lib.FC_HYST_RELAY, 0.01
        cfg.rho, cfg.n_levels = rho_from_delta(0.1), lib.FC_QUANT_MAX_LEVELS
        q = ffi.new("fc_quantizer *")
        if lib.fc_quantizer_init(q, cfg) != lib.FC_OK:
            raise RuntimeError("quantizer init")

        def run(q=q):
            lib.fc_quantizer_reset(q)
            return lib.fc_quantizer_run(q, u_c, y_c, u.size, done)

        if run() != lib.FC_OK:
            raise RuntimeError("quantizer run")
        out[f"quantizer_{kind}"] = best_time(run, min_time) / u.size * 1e9
    # the fuzzy basis of Example 1's step 2 (5 rules, 2 inputs) with its Jacobian
    sc = scenario_mod.load("example1")
    basis = sc.configs[0].fls[1]
    xv = np.array([0.6, 0.45])
    phi, jac = np.empty(basis.n_rules), np.empty(basis.n_rules * basis.n_inputs)
    args = (basis._c_struct, ffi.from_buffer("fc_real[]", xv), ffi.from_buffer("fc_real[]", phi),
            ffi.from_buffer("fc_real[]", jac))
    K = 20000
    if lib.pyfc_speed_fuzzy(args[0], args[1], 1, args[2], args[3]) != lib.FC_OK:
        raise RuntimeError("fuzzy")
    out["fuzzy_basis_jacobian"] = best_time(lambda: lib.pyfc_speed_fuzzy(args[0], args[1], K, args[2], args[3]),
                                            min_time) / K * 1e9
    # a state frame: pack three values (int16, classic CAN), unpack and check it
    from .can.codec import Codec

    codec = Codec(3)._c
    vals = np.array([0.6, 0.45, -0.25])
    vals_c = ffi.from_buffer("fc_real[]", vals)
    msg = ffi.new("fc_can_message *")
    if lib.pyfc_speed_can(codec, vals_c, 1, msg) != lib.FC_OK:
        raise RuntimeError("can")
    out["can_pack_unpack"] = best_time(lambda: lib.pyfc_speed_can(codec, vals_c, K, msg), min_time) / K * 1e9
    return out


# ------------------------------------------------------------------ the closed loop

class ClosedLoopC:
    """A scenario's closed loop in C (pyfc.sim.CLoop, the loop of simulate) with nothing
    recorded and the reference table prepared beforehand: the loop's bare cost."""

    def __init__(self, sc, real: str = "float64"):
        from .sim import CLoop

        self.sc = sc = sc.deployed(real)
        self.ctrl = Controllers(sc.configs, sc.graph, real=real)
        self.loop = CLoop(sc, self.ctrl)

    def reference_table(self, ticks: int) -> tuple[np.ndarray, int]:
        """The rows of y_r derivatives simulate uses, t = k dt; one row (stride 0) when y_r is constant."""
        from .sim import _reference_rows

        return _reference_rows(self.sc, 0, ticks, self.sc.dt)

    def run(self, ticks: int, yr_table=None) -> dict:
        self.ctrl.reset()
        x = np.array(self.sc.x0, dtype=np.float64, order="C")
        yr, stride = yr_table if yr_table is not None else self.reference_table(ticks)
        st, done, failed = self.loop.run(self.loop.state_buffer(x), yr, stride, 0, ticks)
        return {"status": st, "ticks": done, "failed": failed, "x_final": x}


def ring_scenario(N: int):
    """N of Example 1's agents on a ring (agent i has Example 1's agent i mod 3's gains and initial
    state), agent 1 pinned; for N = 3 the ring is Example 1's complete graph."""
    sc = scenario_mod.load("example1")
    A = np.zeros((N, N))
    for i in range(N):
        A[i, (i + 1) % N] = A[(i + 1) % N, i] = 1.0
    mu = np.zeros(N)
    mu[0] = 1.0
    x0 = np.array([sc.x0[i % 3] for i in range(N)])
    p = sc.plant._p
    plant = ExamplePlant("example1", N, p.dist_amplitude, p.dist_omega)
    return dataclasses.replace(sc, name=f"example1-ring{N}", graph=Graph(A, mu),
                               configs=[sc.configs[i % 3] for i in range(N)], plant=plant, x0=x0)


def scipy_continuous(sc, duration: float, rtol: float = 1e-3, atol: float = 1e-6):
    """solve_ivp (RK45) of the continuous, unquantized closed loop; the OdeResult."""
    from scipy.integrate import solve_ivp
    from .numpy_loop import continuous_rhs

    f, y0 = continuous_rhs(sc)
    return solve_ivp(f, (0.0, duration), y0, method="RK45", rtol=rtol, atol=atol)


def time_closed_loop(quick: bool) -> tuple[dict, float, dict]:
    """(ns per tick of each way, example1_s, extra facts)."""
    from .sim import simulate
    from . import numpy_loop

    sc = scenario_mod.load("example1")
    out, facts = {}, {}
    loop = ClosedLoopC(sc)
    full = int(round(sc.duration / sc.dt))
    table = loop.reference_table(full)
    loop.run(100, yr_table=table)  # warm up
    t0 = time.perf_counter()
    r = loop.run(full, yr_table=table)
    t_bare = time.perf_counter() - t0
    if r["status"] != lib.FC_OK or r["ticks"] != full:
        raise RuntimeError(f"the C closed loop of example1 stopped at tick {r['ticks']} (status {r['status']})")
    out["closed_loop_c_tick"] = t_bare / full * 1e9
    facts["example1_ticks"] = full
    # the whole of Example 1 as pyfc.sim.simulate runs it (the C loop, every tick recorded)
    res = simulate(sc)
    if res.failure is not None or res.steps != full:
        raise RuntimeError(f"simulate(example1) stopped: {res.failure}")
    example1_s = best_time(lambda: simulate(sc), 0.0, repeats=1 if quick else 3)
    out["closed_loop_simulate_tick"] = example1_s / full * 1e9
    # the same loop driven tick by tick from Python
    ticks = 200 if quick else 2000
    t_py = best_time(lambda: simulate(sc, duration=ticks * sc.dt, loop="python"), 0.0, repeats=1 if quick else 2)
    out["closed_loop_python_tick"] = t_py / ticks * 1e9
    # pure numpy
    ticks_np = 100 if quick else 1000
    t_np = best_time(lambda: numpy_loop.simulate(sc, duration=ticks_np * sc.dt), 0.0, repeats=1 if quick else 2)
    out["closed_loop_numpy_tick"] = t_np / ticks_np * 1e9
    # scipy, the continuous loop
    try:
        import scipy  # noqa: F401
    except ImportError:
        facts["scipy"] = None
    else:
        import scipy.integrate  # noqa: F401  (the import is not part of the time)

        horizon = 2.0 if quick else 20.0
        t0 = time.perf_counter()
        res = scipy_continuous(sc, horizon)
        t_sp = time.perf_counter() - t0
        facts["scipy"] = {"horizon_s": horizon, "rhs_evaluations": int(res.nfev), "success": bool(res.success),
                          "version": scipy.__version__}
        out["closed_loop_scipy_tick"] = t_sp / (horizon / sc.dt) * 1e9
    return out, example1_s, facts


def time_scaling(quick: bool) -> dict:
    """agent-steps per second of the C closed loop on rings of 3, 64 and 256 of Example 1's agents."""
    res = {}
    for N in SCALING_SIZES:
        loop = ClosedLoopC(ring_scenario(N))
        ticks = max(20, (20000 if not quick else 3000) // N)
        table = loop.reference_table(ticks)
        loop.run(5, yr_table=table)

        def go():
            r = loop.run(ticks, yr_table=table)
            if r["status"] != lib.FC_OK:
                raise RuntimeError(f"ring of {N}: stopped at tick {r['ticks']} (status {r['status']})")

        t = best_time(go, 0.0, repeats=2 if quick else 3)
        res[str(N)] = N * ticks / t
    return res


def measure(quick: bool = False) -> dict:
    min_time = 0.04 if quick else 0.5
    ns = {}
    for n in (2, 3, 4):
        # the n = 4 reference takes ~0.25 s a step: timed in the full run only, on few calls
        ns.update(time_steps(StepCase.load(STEP_SCENARIOS[n]), min_time, with_reference=not (quick and n > 3),
                             reference_min_time=0.0 if n > 3 else None))
    for n in (2, 3, 4):
        ns[f"floor_n{n}"] = time_floor(n, min_time)
    ns.update(time_kernels(min_time))
    loop_ns, example1_s, facts = time_closed_loop(quick)
    ns.update(loop_ns)
    ratios = {
        "c_loop_vs_numpy_n2": ns["step_numpy_ref_n2"] / ns["step_c_loop_n2"],
        "c_loop_vs_numpy_n3": ns["step_numpy_ref_n3"] / ns["step_c_loop_n3"],
        "cffi_call_vs_c_loop_n2": ns["step_cffi_n2"] / ns["step_c_loop_n2"],
        "closed_loop_c_vs_scipy": (ns["closed_loop_scipy_tick"] / ns["closed_loop_c_tick"]
                                   if "closed_loop_scipy_tick" in ns else None),
        "step_vs_floor_n2": ns["step_c_loop_n2"] / ns["floor_n2"],
        "step_vs_floor_n3": ns["step_c_loop_n3"] / ns["floor_n3"],
        "step_vs_floor_n4": ns["step_c_loop_n4"] / ns["floor_n4"],
    }
    return {"machine": machine(), "ns_per_step": ns, "ratios": ratios, "example1_s": example1_s,
            "scaling": time_scaling(quick), "_facts": facts}


def _text(r: dict) -> str:
    ns, ra, f = r["ns_per_step"], r["ratios"], r["_facts"]
    counts = ffi.new("int[4]")
    lines = [f"machine: {r['machine']}", "", "controller step, ns per step (agent 1 at its initial state):",
             f"{'n':>3} {'Agent.step':>12} {'raw cffi':>10} {'C loop':>10} {'reference':>12} {'floor':>8} "
             f"{'chain':>8} {'C loop, jets':>13}"]
    for n in (2, 3, 4):
        if f"step_c_loop_n{n}" not in ns:
            continue

        def cell(k, w):
            return f"{ns[k]:>{w}.0f}" if k in ns else f"{'-':>{w}}"
        lines.append(f"{n:>3} {cell(f'step_cffi_n{n}', 12)} {cell(f'step_cffi_raw_n{n}', 10)} "
                     f"{cell(f'step_c_loop_n{n}', 10)} {cell(f'step_numpy_ref_n{n}', 12)} {cell(f'floor_n{n}', 8)} "
                     f"{cell(f'chain_n{n}', 8)} {cell(f'step_c_loop_jets_n{n}', 13)}")
    parts = []
    for n in (2, 3, 4):
        lib.pyfc_speed_floor_counts(n, counts)
        parts.append(f"n = {n}: {counts[0]} exp, {counts[1]} tanh, {counts[2]} sqrt, {counts[3]} cbrt")
    lines.append("floor = the step's exp/tanh/sqrt/cbrt calls alone: " + "; ".join(parts))
    lines.append("chain = those of the calls that wait for one another, one after another (their latency)")
    lines.append("C loop: the kernel the scenario gets (the closed form for all three)")
    lines += ["", "kernels, ns per call:"]
    for k in ("quantizer_hysteresis", "quantizer_log", "fuzzy_basis_jacobian", "can_pack_unpack"):
        lines.append(f"  {k:<24} {ns[k]:>8.1f}")
    lines += ["", "Example 1 closed loop (3 agents), ns per control period (0.01 s simulated):"]
    for k, what in (("closed_loop_c_tick", "C loop, bare (pyfc_sim_run)"),
                    ("closed_loop_simulate_tick", "pyfc.sim.simulate (C loop, recorded)"),
                    ("closed_loop_python_tick", "simulate(loop='python')"),
                    ("closed_loop_numpy_tick", "numpy loop"), ("closed_loop_scipy_tick", "scipy RK45, continuous")):
        lines.append(f"  {what:<38} {ns[k]:>10.0f}" if k in ns else f"  {what:<38} {'(scipy not installed)':>10}")
    lines.append(f"  the whole of Example 1 ({f['example1_ticks']} ticks, 500 s) through pyfc.sim.simulate: "
                 f"{r['example1_s']:.3f} s")
    lines += ["", "ratios (vs: speedup of the faster pyfc path; step_vs_floor: cost ratio):"]
    for k in RATIO_KEYS:
        v = ra[k]
        lines.append(f"  {k:<24} {v:>10.1f}" if v is not None else f"  {k:<24} {'n/a':>10}")
    lines += ["", "C closed loop on a ring of Example 1's agents (agent 1 pinned):"]
    base = r["scaling"]["3"]
    for N, v in r["scaling"].items():
        lines.append(f"  N = {N:>4}: {v:>12.0f} agent-steps/s  ({1e9 / v:>6.0f} ns per agent-step, "
                     f"x{base / v:.2f} the cost at N = 3)")
    return "\n".join(lines)


def main(args) -> int:
    r = measure(quick=bool(getattr(args, "quick", False)))
    if getattr(args, "json", False):
        r = {k: v for k, v in r.items() if not k.startswith("_")}
        from .cli import _dumps  # no NaN / Infinity tokens
        print(_dumps(r))
    else:
        print(_text(r))
    return 0
