"""The controllers of a whole network, stepped in one C call per tick."""
from __future__ import annotations

from typing import Sequence

import numpy as np
from numpy.typing import ArrayLike

from . import _backend
from ._arrays import real_array
from ._status import check
from .agent import AgentConfig, _fill_config
from .graph import Graph


class Controllers:
    """One fc_agent per node of `graph`, all of one order, sharing a workspace.

    real: the controllers' arithmetic, "float64" or "float32" (pyfc._core_f32, the
    firmware's); every fc_real buffer below has its dtype (`self.dtype`).
    """

    def __init__(self, configs: Sequence[AgentConfig], graph: Graph, real: str = "float64") -> None:
        self.backend = be = _backend.get(real)
        self.real, self.dtype = real, be.dtype
        ffi, lib = be.ffi, be.lib
        if len(configs) != graph.n_agents:
            raise ValueError(f"need one AgentConfig per agent: {graph.n_agents}, got {len(configs)}")
        orders = sorted({int(c.order) for c in configs})
        if len(orders) != 1:
            raise ValueError(f"a network must have one order for every agent; got orders {orders}")
        self.graph, self.configs = graph, list(configs)
        self.n_agents, self.order = graph.n_agents, orders[0]
        self.slot_index, self.slot_weight = graph.slot_tables()
        self.max_slots = self.slot_index.shape[1]
        self._agents = ffi.new("fc_agent[]", self.n_agents)
        for i, cfg in enumerate(configs):
            c = _fill_config(cfg, len(graph.neighbours(i)), be)
            check(lib.fc_agent_init(ffi.addressof(self._agents, i), c), f"agent {i + 1} configuration")
        size = max(lib.fc_agent_workspace_size(ffi.addressof(self._agents, i)) for i in range(self.n_agents))
        self._work = be.array(max(1, size))
        self._mu = np.ascontiguousarray(graph.pinning, dtype=be.dtype)
        self._weight = np.ascontiguousarray(self.slot_weight, dtype=be.dtype)
        self._u = be.array(self.n_agents)
        self._qu = be.array(self.n_agents)
        self._failed = ffi.new("int *")
        self._c = dict(
            work=be.buffer(self._work),
            idx=ffi.from_buffer("int[]", self.slot_index),
            w=be.buffer(self._weight),
            mu=be.buffer(self._mu),
            u=be.buffer(self._u),
            qu=be.buffer(self._qu),
        )
        # zero-copy views of the estimates inside the C structs
        raw = ffi.buffer(self._agents)
        size_a, item = ffi.sizeof("fc_agent"), be.dtype.itemsize
        R, O = lib.FC_MAX_RULES, lib.FC_MAX_ORDER
        self._theta_view = np.ndarray((self.n_agents, O, R), be.dtype, raw, ffi.offsetof("fc_agent", "theta"),
                                      (size_a, R * item, item))
        self._lambda_view = np.ndarray((self.n_agents, O), be.dtype, raw, ffi.offsetof("fc_agent", "lambda"),
                                       (size_a, item))
        self.n_rules = max([b.n_rules for c in configs for b in (c.fls or []) if b is not None] or [0])

    @property
    def workspace_size(self) -> int:
        return self._work.size

    def reset(self) -> None:
        ffi, lib = self.backend.ffi, self.backend.lib
        for i in range(self.n_agents):
            lib.fc_agent_reset(ffi.addressof(self._agents, i))

    def theta(self) -> np.ndarray:
        """(N, n, M) own estimates theta_{i,q} (zeros where step q has no basis)."""
        return self._theta_view[:, : self.order, : self.n_rules].copy()

    def lam(self) -> np.ndarray:
        """(N, n) the estimates lambda_{i,q}."""
        return self._lambda_view[:, : self.order].copy()

    def step_c(self, x_c, yr_c, dt: float) -> int:
        """The hot path: x_c, yr_c cffi buffers of fc_real (self.dtype); results in self._u, self._qu."""
        c = self._c
        return self.backend.lib.fc_network_step(self._agents, self.n_agents, self.max_slots, x_c, c["idx"], c["w"],
                                                c["mu"], yr_c, dt, c["work"], self._work.size, c["u"], c["qu"],
                                                self._failed)

    def step(self, x: ArrayLike, yr: ArrayLike, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """One tick for every agent: x (N, n) sampled states, yr (n+1,) reference derivatives,
        rounded to the controllers' arithmetic."""
        xv = real_array(x, "x", (self.n_agents, self.order), self.dtype)
        yv = real_array(yr, "yr", (self.order + 1,), self.dtype)
        st = self.step_c(self.backend.buffer(xv), self.backend.buffer(yv), float(dt))
        if st != self.backend.lib.FC_OK:
            who = self._failed[0]
            check(st, f"network step (agent {who + 1})" if who >= 0 else "network step")
        return self._u.copy(), self._qu.copy()
