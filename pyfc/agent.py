"""One agent's controller (wraps fc_agent): configuration, step, evaluation."""
from __future__ import annotations

import dataclasses
import math
from typing import Any, Sequence

import numpy as np
from numpy.typing import ArrayLike

from . import _backend
from ._arrays import load_into, real_array
from ._status import check
from .fuzzy import FuzzyBasis
from .quantizer import KINDS, READINGS, rho_from_delta

lib = _backend.get("float64").lib  # the constants: the same in every backend
MAX_ORDER = lib.FC_MAX_ORDER
MAX_SLOTS = lib.FC_MAX_NEIGHBOURS
ROOT_MODES = {"exact": lib.FC_ROOT_EXACT, "smooth": lib.FC_ROOT_SMOOTH}
# how fc_agent evaluates the design: the closed form where it applies, or the jets (docs/performance.md)
KERNELS = {"auto": lib.FC_KERNEL_AUTO, "jets": lib.FC_KERNEL_JETS, "closed": lib.FC_KERNEL_CLOSED}


@dataclasses.dataclass
class QuantizerSpec:
    kind: str = "hysteresis"
    u_min: float = 0.01
    delta: float = 0.1
    reading: str = "relay"
    n_levels: int = lib.FC_QUANT_MAX_LEVELS


@dataclasses.dataclass
class AgentConfig:
    """Parameters of one agent; per-step sequences have length `order`.

    fls[q-1] is the fuzzy basis of step q (with q inputs) or None; theta0[q-1]
    its initial estimate (a scalar fills every rule).
    """

    order: int
    c: Sequence[float]
    m: float
    p: float
    powers: Sequence[int] | None = None  # p_1..p_{n-1}; default all 3
    gamma: Sequence[float] | None = None  # default 1
    gamma_nb: Sequence[float] | None = None  # default = gamma
    chi: Sequence[float] | None = None  # default 0.01
    eta: Sequence[float] | None = None  # default 1
    eps_bar: Sequence[float] | None = None  # default 0.01
    kappa: float = 0.01
    delta: float | None = None  # default: the quantizer's delta
    fls: Sequence[FuzzyBasis | None] | None = None
    theta0: Sequence[float | Sequence[float]] | None = None
    lambda0: Sequence[float] | None = None
    root_mode: str = "exact"  # or "smooth" (root_eps)
    root_eps: float = 1e-3
    phi_max: float = 3.0  # soft cap on varphi in the robust terms; 0 = the literal design
    # the robust design (docs/regularisation.md); each 0 turns its part off
    state_resolution: float = 0.0  # rounding bound of the x_1 values received; smooths the roots at their noise
    root_slope_eps: float = 1e-5  # the roots' derivatives (not values) smoothed at this scale
    gain_bound: float = 0.5  # sampled-loop gain bound: lambda_q <= lambda_max,q(dt)
    theta_max: float = 0.0  # box |theta| <= theta_max
    kernel: str = "auto"  # "closed" (a basis at the last step only, or none), "jets" (any), "auto"
    quantizer: QuantizerSpec = dataclasses.field(default_factory=QuantizerSpec)

    def per_step(self, name: str, default: float) -> np.ndarray:
        value = getattr(self, name)
        if value is None:
            return np.full(self.order, float(default))
        arr = real_array(value, name)
        if arr.ndim == 0:
            return np.full(self.order, float(arr))
        if arr.shape != (self.order,):
            raise ValueError(f"{name} must have one value per step: shape ({self.order},), got {arr.shape}")
        return arr


def _fill_config(cfg: AgentConfig, n_slots: int, backend=None):
    """cfg as an fc_agent_config of `backend` (default float64), every value rounded to its fc_real."""
    be = backend or _backend.get("float64")
    if isinstance(cfg.order, bool) or not isinstance(cfg.order, (int, np.integer)):
        raise TypeError(f"order must be an integer in 1..{MAX_ORDER}")
    n = int(cfg.order)
    if not 1 <= n <= MAX_ORDER:
        raise ValueError(f"order must be in 1..{MAX_ORDER}, got {n}")
    if not 0 <= n_slots <= MAX_SLOTS:
        raise ValueError(f"an agent may have 0..{MAX_SLOTS} neighbours, got {n_slots}")
    c = be.ffi.new("fc_agent_config *")
    c.order, c.n_slots = n, n_slots
    powers = [3] * (n - 1) if cfg.powers is None else list(cfg.powers)
    if len(powers) != n - 1:
        raise ValueError(f"powers must list p_1..p_{{n-1}}: {n - 1} odd integers, got {len(powers)}")
    for k, pk in enumerate(powers):
        if isinstance(pk, bool) or not isinstance(pk, (int, np.integer)):
            raise TypeError(f"powers[{k}] must be an odd integer in 1..{lib.FC_MAX_POWER}")
        c.power[k] = int(pk)
    for name, default in (("c", None), ("gamma", 1.0), ("chi", 0.01), ("eta", 1.0), ("eps_bar", 0.01)):
        if default is None and getattr(cfg, name) is None:
            raise ValueError(f"{name} is required: one value per step")
        vals = cfg.per_step(name, default if default is not None else 0.0)
        for k in range(n):
            getattr(c, name)[k] = vals[k]
    gnb = cfg.per_step("gamma_nb", 0.0) if cfg.gamma_nb is not None else cfg.per_step("gamma", 1.0)
    for k in range(n):
        c.gamma_nb[k] = gnb[k]
    lam0 = cfg.per_step("lambda0", 0.0)
    for k in range(n):
        c.lambda0[k] = lam0[k]
    c.m, c.p, c.kappa = float(cfg.m), float(cfg.p), float(cfg.kappa)
    qs = cfg.quantizer
    if qs.kind not in KINDS:
        raise ValueError(f"quantizer.kind must be one of {sorted(KINDS)}, got {qs.kind!r}")
    if qs.reading not in READINGS:
        raise ValueError(f"quantizer.reading must be one of {sorted(READINGS)}, got {qs.reading!r}")
    if not (0.0 < qs.delta < 1.0):
        raise ValueError(f"quantizer.delta must lie in (0, 1), got {qs.delta}")
    c.quantizer.kind, c.quantizer.reading = KINDS[qs.kind], READINGS[qs.reading]
    c.quantizer.u_min, c.quantizer.rho = float(qs.u_min), rho_from_delta(float(qs.delta))
    c.quantizer.n_levels = int(qs.n_levels)
    c.delta = float(qs.delta if cfg.delta is None else cfg.delta)
    if cfg.root_mode not in ROOT_MODES:
        raise ValueError(f"root_mode must be one of {sorted(ROOT_MODES)}, got {cfg.root_mode!r}")
    c.root_mode, c.root_eps = ROOT_MODES[cfg.root_mode], float(cfg.root_eps)
    c.phi_max = float(cfg.phi_max)
    for name in ("state_resolution", "root_slope_eps", "gain_bound", "theta_max"):
        v = getattr(cfg, name)
        if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)):
            raise TypeError(f"{name} must be a real number >= 0")
        if not (math.isfinite(float(v)) and float(v) >= 0.0):
            raise ValueError(f"{name} must be finite and >= 0 (0: off), got {v}")
        setattr(c, name, float(v))
    if cfg.kernel not in KERNELS:
        raise ValueError(f"kernel must be one of {sorted(KERNELS)}, got {cfg.kernel!r}")
    c.kernel = KERNELS[cfg.kernel]
    fls = [None] * n if cfg.fls is None else list(cfg.fls)
    if len(fls) != n:
        raise ValueError(f"fls must have one entry (a FuzzyBasis or None) per step: {n}, got {len(fls)}")
    theta0 = [0.0] * n if cfg.theta0 is None else list(cfg.theta0)
    if len(theta0) != n:
        raise ValueError(f"theta0 must have one entry per step: {n}, got {len(theta0)}")
    for q, basis in enumerate(fls):
        if basis is None:
            continue
        if not isinstance(basis, FuzzyBasis):
            raise TypeError(f"fls[{q}] must be a FuzzyBasis or None")
        if basis.n_inputs != q + 1:
            raise ValueError(f"fls[{q}] (step {q + 1}) must have {q + 1} inputs, got {basis.n_inputs}")
        c.has_fls[q] = 1
        c.fls[q] = basis.c_struct(be)[0]
        t0 = real_array(theta0[q], f"theta0[{q}]")
        if t0.ndim != 0 and t0.shape != (basis.n_rules,):
            raise ValueError(f"theta0[{q}] must be a number or {basis.n_rules} values (one per rule), got shape {t0.shape}")
        t0 = np.broadcast_to(t0, (basis.n_rules,))
        for w in range(basis.n_rules):
            c.theta0[q][w] = t0[w]
    return c


class Agent:
    """fc_agent with its own workspace, input buffers and output.

    real: the controller's arithmetic, "float64" (pyfc._core) or "float32" (pyfc._core_f32,
    the firmware's); inputs are rounded to it, outputs are in it.
    """

    def __init__(self, config: AgentConfig, n_slots: int, real: str = "float64") -> None:
        self.config = config
        self.order = n = int(config.order)
        self.n_slots = B = int(n_slots)
        self.real = real
        self._be = be = _backend.get(real)
        ffi, lib = be.ffi, be.lib
        self._cfg = _fill_config(config, self.n_slots, be)
        self._a = ffi.new("fc_agent *")
        check(lib.fc_agent_init(self._a, self._cfg), "AgentConfig")
        self._work = be.array(max(1, lib.fc_agent_workspace_size(self._a)))
        self._work_c = be.buffer(self._work)
        self._out = ffi.new("fc_agent_output *")
        # the inputs are copied into these, so a step makes no allocation on the C side
        self._x, self._xnb, self._anb, self._yr = be.array(n), be.array((B, n)), be.array(B), be.array(n + 1)
        self._in_c = [be.buffer(v) for v in (self._x, self._xnb, self._anb, self._yr)]
        # zero-copy views of the output struct, copied into each result
        raw = ffi.buffer(self._out)
        R, O, S = lib.FC_MAX_RULES, lib.FC_MAX_ORDER, lib.FC_MAX_NEIGHBOURS

        def view(field, shape):
            return np.ndarray(shape, be.dtype, raw, ffi.offsetof("fc_agent_output", field))

        self._o = {k: view(k, (O,)) for k in ("e", "alpha", "abar", "phi", "known", "lambda_dot")}
        self._o_theta = view("theta_dot", (O, R))
        self._o_theta_nb = view("theta_nb_dot", (S, O, R))
        fls = list(config.fls or [None] * n)
        self._rules = [None if b is None else b.n_rules for b in fls]

    @property
    def kernel(self) -> str:
        """The kernel init chose: "closed" or "jets"."""
        return {lib.FC_KERNEL_JETS: "jets", lib.FC_KERNEL_CLOSED: "closed"}[self._a.kernel]

    @property
    def workspace_size(self) -> int:
        return int(self._be.lib.fc_agent_workspace_size(self._a))

    @property
    def root_eps(self) -> np.ndarray:
        """The smoothing of each stage's root that init derived from state_resolution (0: exact)."""
        return np.array([self._a.root_eps_q[q] for q in range(self.order - 1)])

    def lambda_max(self, a_nb: ArrayLike | None = None, mu: float = 0.0, dt: float = 0.01) -> np.ndarray:
        """The projection bounds lambda_max,q of a step at control period dt with live weights a_nb
        (inf where there is none)."""
        load_into(self._anb, np.zeros(0) if a_nb is None else a_nb, "a_nb")
        be = self._be
        out = be.ffi.new("fc_real[]", lib.FC_MAX_ORDER)
        check(be.lib.fc_agent_lambda_max(self._a, self._in_c[2], float(mu), float(dt), out), "Agent.lambda_max")
        vals = np.array(be.ffi.unpack(out, self.order))
        # no bound: FC_REAL_MAX, the largest finite value of the arithmetic
        return np.where(vals >= np.finfo(be.dtype).max, np.inf, vals)

    def reset(self) -> None:
        """Back to the initial estimates (and the quantizer's initial state)."""
        self._be.lib.fc_agent_reset(self._a)

    @property
    def lam(self) -> np.ndarray:
        lam = getattr(self._a, "lambda")  # a Python keyword, so no attribute syntax
        return np.array(self._be.ffi.unpack(lam, self.order))

    def estimate_views(self) -> tuple[np.ndarray, np.ndarray]:
        """Zero-copy views of the estimates in the C struct, for recording a run: theta
        (n, FC_MAX_RULES) (rule w of step q at [q - 1, w]) and lambda (n,)."""
        ffi, dtype = self._be.ffi, self._be.dtype
        raw = ffi.buffer(self._a)
        theta = np.ndarray((self.order, lib.FC_MAX_RULES), dtype, raw, ffi.offsetof("fc_agent", "theta"))
        lam = np.ndarray((self.order,), dtype, raw, ffi.offsetof("fc_agent", "lambda"))
        return theta, lam

    def theta(self, step: int) -> np.ndarray:
        """theta_q for step q = 1..n (empty where there is no basis)."""
        basis = self._basis(step)
        return np.array([self._a.theta[step - 1][w] for w in range(basis.n_rules)]) if basis else np.empty(0)

    def theta_nb(self, slot: int, step: int) -> np.ndarray:
        basis = self._basis(step)
        return np.array([self._a.theta_nb[slot][step - 1][w] for w in range(basis.n_rules)]) if basis else np.empty(0)

    def _basis(self, step: int):
        fls = self.config.fls
        return None if fls is None else fls[step - 1]

    def _inputs(self, x, x_nb, a_nb, mu, yr) -> float:
        n = self.order
        load_into(self._x, x, "x")
        load_into(self._xnb, np.zeros((0, n)) if x_nb is None else x_nb, "x_nb")
        load_into(self._anb, np.zeros(0) if a_nb is None else a_nb, "a_nb")
        mu = float(mu)  # its range: the C core's check
        if yr is None:
            if mu > 0:  # a pinned agent tracks y_r: y_r = 0 in its place would be a silent guess
                raise ValueError(f"yr is required for a pinned agent (mu = {mu:g} > 0): "
                                 f"[y_r, y_r', ..., y_r^({n})], {n + 1} values")
            self._yr.fill(0.0)  # unused: with mu = 0 the reference does not enter the design
        else:
            load_into(self._yr, yr, "yr")
        return float(mu)

    def _result(self) -> dict:
        o, n, v = self._out, self.order, self._o
        res = {
            "u": o.u, "qu": o.qu, "v": o.v,
            "e": v["e"][:n].copy(),
            "alpha": v["alpha"][: n - 1].copy(),
            "abar": v["abar"][:n].copy(),
            "phi": v["phi"][: n - 1].copy(),
            "K": v["known"][: n - 1].copy(),
            "lamdot": v["lambda_dot"][:n].copy(),
        }
        res["theta_dot"] = [None if M is None else self._o_theta[q, :M].copy() for q, M in enumerate(self._rules)]
        res["theta_nb_dot"] = [[None if M is None else self._o_theta_nb[s, q, :M].copy()
                                for q, M in enumerate(self._rules[: n - 1])] for s in range(self.n_slots)]
        return res

    def eval(self, x: ArrayLike, x_nb: ArrayLike | None = None, a_nb: ArrayLike | None = None, mu: float = 0.0,
             yr: ArrayLike | None = None) -> dict[str, Any]:
        """Every design quantity at the current estimates; nothing advances (the arguments: :meth:`step`'s)."""
        mu = self._inputs(x, x_nb, a_nb, mu, yr)
        xc, xnc, anc, yrc = self._in_c
        st = self._be.lib.fc_agent_eval(self._a, xc, xnc, anc, mu, yrc, self._work_c, self._work.size, self._out)
        check(st, "Agent.eval")
        return self._result()

    def step(self, x: ArrayLike, x_nb: ArrayLike | None = None, a_nb: ArrayLike | None = None, mu: float = 0.0,
             yr: ArrayLike | None = None, dt: float = 0.01) -> dict[str, Any]:
        """One control period: the control on the sampled states, then the estimates advanced by dt.

        x: (n,) this agent's states; x_nb: (slots, n) its neighbours' (one row per slot, in the
        order of its neighbours); a_nb: (slots,) their weights a_ij; mu: its pinning gain; yr:
        [y_r, y_r', ..., y_r^(n)] (required when mu > 0). Returns a dict of the design's
        quantities: "u", "qu" (q(u), what the plant gets), "e", "alpha", "lamdot", ...
        """
        if isinstance(dt, bool) or not isinstance(dt, (int, float, np.integer, np.floating)) \
                or not (math.isfinite(dt) and dt > 0):
            raise ValueError(f"dt must be a finite number > 0, got {dt!r}")
        mu = self._inputs(x, x_nb, a_nb, mu, yr)
        xc, xnc, anc, yrc = self._in_c
        st = self._be.lib.fc_agent_step(self._a, xc, xnc, anc, mu, yrc, float(dt), self._work_c, self._work.size,
                                        self._out)
        check(st, "Agent.step")
        return self._result()
