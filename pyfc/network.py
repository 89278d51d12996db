"""The controllers of a whole network, stepped in one C call per tick."""
from __future__ import annotations

from typing import Sequence

import numpy as np

from ._arrays import real_array
from ._core import ffi, lib
from ._status import check
from .agent import AgentConfig, _fill_config
from .graph import Graph


class Controllers:
    """One fc_agent per node of `graph`, all of one order, sharing a workspace."""

    def __init__(self, configs: Sequence[AgentConfig], graph: Graph):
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
            c = _fill_config(cfg, len(graph.neighbours(i)))
            check(lib.fc_agent_init(ffi.addressof(self._agents, i), c), f"agent {i + 1} configuration")
        size = max(lib.fc_agent_workspace_size(ffi.addressof(self._agents, i)) for i in range(self.n_agents))
        self._work = np.empty(max(1, size))
        self._mu = np.ascontiguousarray(graph.pinning)
        self._u = np.empty(self.n_agents)
        self._qu = np.empty(self.n_agents)
        self._failed = ffi.new("int *")
        self._c = dict(
            work=ffi.from_buffer("fc_real[]", self._work),
            idx=ffi.from_buffer("int[]", self.slot_index),
            w=ffi.from_buffer("fc_real[]", self.slot_weight),
            mu=ffi.from_buffer("fc_real[]", self._mu),
            u=ffi.from_buffer("fc_real[]", self._u),
            qu=ffi.from_buffer("fc_real[]", self._qu),
        )
        # zero-copy views of the estimates inside the C structs
        raw = ffi.buffer(self._agents)
        size_a = ffi.sizeof("fc_agent")
        R, O = lib.FC_MAX_RULES, lib.FC_MAX_ORDER
        self._theta_view = np.ndarray((self.n_agents, O, R), np.float64, raw, ffi.offsetof("fc_agent", "theta"),
                                      (size_a, R * 8, 8))
        self._lambda_view = np.ndarray((self.n_agents, O), np.float64, raw, ffi.offsetof("fc_agent", "lambda"),
                                       (size_a, 8))
        self.n_rules = max([b.n_rules for c in configs for b in (c.fls or []) if b is not None] or [0])

    @property
    def workspace_size(self) -> int:
        return self._work.size

    def reset(self) -> None:
        for i in range(self.n_agents):
            lib.fc_agent_reset(ffi.addressof(self._agents, i))

    def theta(self) -> np.ndarray:
        """(N, n, M) own estimates theta_{i,q} (zeros where step q has no basis)."""
        return self._theta_view[:, : self.order, : self.n_rules].copy()

    def lam(self) -> np.ndarray:
        return self._lambda_view[:, : self.order].copy()

    def step_c(self, x_c, yr_c, dt: float) -> int:
        """The hot path: x_c, yr_c cffi buffers; results in self._u, self._qu."""
        return lib.fc_network_step(self._agents, self.n_agents, self.max_slots, x_c, self._c["idx"], self._c["w"],
                                   self._c["mu"], yr_c, dt, self._c["work"], self._work.size,
                                   self._c["u"], self._c["qu"], self._failed)

    def step(self, x, yr, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """One tick for every agent: x (N, n) sampled states, yr (n+1,) reference derivatives."""
        xv = real_array(x, "x", (self.n_agents, self.order))
        yv = real_array(yr, "yr", (self.order + 1,))
        st = self.step_c(ffi.from_buffer("fc_real[]", xv), ffi.from_buffer("fc_real[]", yv), float(dt))
        if st != lib.FC_OK:
            who = self._failed[0]
            check(st, f"network step (agent {who + 1})" if who >= 0 else "network step")
        return self._u.copy(), self._qu.copy()
