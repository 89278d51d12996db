"""Communication graph: validation and neighbour lists."""
from __future__ import annotations

import numpy as np

from ._arrays import as_real


class Graph:
    """Undirected weighted graph with pinning gains.

    adjacency: (N, N), square, symmetric, zero diagonal, non-negative, connected.
    pinning: (N,), non-negative, at least one agent pinned (> 0).
    """

    def __init__(self, adjacency, pinning):
        A = as_real(adjacency, "adjacency").astype(np.float64)
        mu = as_real(pinning, "pinning").astype(np.float64)
        if A.ndim != 2 or A.shape[0] != A.shape[1] or A.shape[0] < 1:
            raise ValueError(f"adjacency must be a square (N, N) matrix, got shape {A.shape}")
        N = A.shape[0]
        if not np.all(np.isfinite(A)):
            raise ValueError("adjacency must be finite (no NaN or Inf)")
        if np.any(A < 0):
            raise ValueError("adjacency must be non-negative: a_ij >= 0")
        if np.any(np.diag(A) != 0):
            raise ValueError("adjacency must be zero on the diagonal: a_ii = 0 (no self-loops)")
        if not np.array_equal(A, A.T):
            raise ValueError("adjacency must be symmetric: a_ij = a_ji (the graph is undirected)")
        if mu.shape != (N,):
            raise ValueError(f"pinning must have one gain per agent: shape ({N},), got {mu.shape}")
        if not np.all(np.isfinite(mu)) or np.any(mu < 0):
            raise ValueError("pinning gains must be finite and >= 0")
        if not np.any(mu > 0):
            raise ValueError("at least one agent must be pinned to the reference (pinning > 0)")
        if not _connected(A):
            raise ValueError("the graph must be connected: some agents cannot reach the others")
        self.adjacency, self.pinning, self.n_agents = A, mu, N

    def neighbours(self, i: int) -> np.ndarray:
        return np.flatnonzero(self.adjacency[i] > 0)

    @property
    def max_degree(self) -> int:
        return int(max(len(self.neighbours(i)) for i in range(self.n_agents)))

    def slot_tables(self) -> tuple[np.ndarray, np.ndarray]:
        """(index, weight), each (N, max_degree): slot b of agent i; index -1 pads."""
        B = max(self.max_degree, 1)
        idx = np.full((self.n_agents, B), -1, dtype=np.intc)
        w = np.zeros((self.n_agents, B))
        for i in range(self.n_agents):
            nb = self.neighbours(i)
            idx[i, : len(nb)] = nb
            w[i, : len(nb)] = self.adjacency[i, nb]
        return idx, w


def _connected(A: np.ndarray) -> bool:
    N = A.shape[0]
    seen, stack = {0}, [0]
    while stack:
        i = stack.pop()
        for j in np.flatnonzero(A[i] > 0):
            if j not in seen:
                seen.add(int(j))
                stack.append(int(j))
    return len(seen) == N
