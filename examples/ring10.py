"""A 10-agent ring of the paper's Example 1 agents, built in code without any TOML file.

Agent 1 is pinned to the leader (y_r = 2), and every agent talks only to its two ring
neighbours. The controllers are Example 1's (the robust design, a fuzzy basis at step 2,
the hysteresis quantizer); the plants are Example 1's second-order agents.

    python examples/ring10.py [--duration SECONDS] [--json]

prints each agent's tail tracking error and exits 0 when every agent converged
(max |y_i - y_r| over the last 10 % of the horizon below --tolerance).
"""
from __future__ import annotations

import argparse
import json
import sys

import numpy as np

import pyfc

N = 10
Y_R = 2.0


def agent_config(c: list[float], m: float, p: float, lambda0: list[float]) -> pyfc.AgentConfig:
    """One of Example 1's agents (pyfc/scenarios/example1.toml's [controller] and [quantizer])."""
    return pyfc.AgentConfig(
        order=2, c=c, m=m, p=p, powers=[3],
        gamma=[1.0, 3.0], chi=0.01, eta=1.0, eps_bar=0.01, kappa=0.01,
        fls=[None, pyfc.FuzzyBasis.grid([2.0, 1.0, 0.0, -1.0, -2.0], sigma=2.0, n_inputs=2)],
        theta0=[0.0, 0.2], lambda0=lambda0,
        root_mode="exact", phi_max=3.0, root_slope_eps=1e-5, gain_bound=0.5, theta_max=10.0,  # design "robust"
        quantizer=pyfc.QuantizerSpec(kind="hysteresis", u_min=0.01, delta=0.1, reading="relay"),
    )


def ring(n_agents: int = N) -> pyfc.Network:
    """The ring: a_{i,i+1} = a_{i+1,i} = 1 (mod N), agent 1 pinned."""
    A = np.zeros((n_agents, n_agents))
    for i in range(n_agents):
        A[i, (i + 1) % n_agents] = A[(i + 1) % n_agents, i] = 1.0
    mu = np.zeros(n_agents)
    mu[0] = 1.0
    leader = agent_config(c=[0.15, 0.05], m=0.5, p=0.1, lambda0=[0.0, 0.2])  # Example 1's agent 1
    follower = agent_config(c=[0.35, 0.01], m=0.25, p=0.08, lambda0=[0.0, 0.2])  # its agents 2 and 3
    x0 = np.column_stack([np.linspace(0.6, 0.75, n_agents), np.linspace(0.45, 0.6, n_agents)])
    plant = pyfc.ExamplePlant("example1", n_agents, disturbance_amplitude=0.02, disturbance_omega=0.005)
    return pyfc.Network(A, mu, [leader] + [follower] * (n_agents - 1), plant, x0, reference=Y_R,
                        dt=0.01, duration=2000.0, state_resolution="auto", name="ring10")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=None, help="seconds (default: 2000: a ring pinned at one agent converges more slowly than Example 1)")
    ap.add_argument("--tolerance", type=float, default=0.02, help="tail max |y_i - y_r| (default: 0.02)")
    ap.add_argument("--json", action="store_true", help="print the metrics as one JSON object")
    args = ap.parse_args(argv)
    result = pyfc.simulate(ring(), duration=args.duration)
    m = result.metrics()
    tails = [a["tail_max_abs_error"] for a in m["agents"]]
    ok = m["bounded"] and max(tails) < args.tolerance
    if args.json:
        print(json.dumps({**m, "converged": ok}))
    else:
        for a in m["agents"]:
            print(f"agent {a['id']:2d}: final |y - y_r| {a['final_abs_error']:.3g}, "
                  f"tail max {a['tail_max_abs_error']:.3g}, jumps {a['jumps']}")
        print(f"{'converged' if ok else 'NOT converged'}: tail max |y_i - y_r| {max(tails):.3g} "
              f"(tolerance {args.tolerance:g}) over {m['tail_window_s'][0]:g}..{m['tail_window_s'][1]:g} s")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
