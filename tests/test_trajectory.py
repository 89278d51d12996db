"""K_q along a simulated trajectory equals d alpha_{q-1}/dt minus the unknown parts.

The plant has a known f_1 that the controller does not model; along the
closed-loop trajectory d alpha_1/dt = K_2 + sum (d alpha_1/d x) f_1. The
partials of the unknown part come from central differences of the C
controller itself, and d alpha_1/dt from the recorded trajectory.
"""
import numpy as np

from pyfc import FuzzyBasis
from pyfc.agent import Agent, AgentConfig, QuantizerSpec
from pyfc.plants import StrictFeedbackPlant
from pyfc.reference_signal import Reference


def f1(x1):
    return 0.3 * np.sin(x1)


def test_K_is_the_known_part_of_d_alpha_dt():
    A = np.array([[0, 1, 1], [1, 0, 1], [1, 1, 0]], float)
    mu = [1.0, 0.0, 0.0]
    nb = [[1, 2], [0, 2], [0, 1]]
    basis = FuzzyBasis.grid([2, 1, 0, -1, -2], 2.0, 2)
    agents = [Agent(AgentConfig(order=2, c=[0.5, 0.3], m=0.5, p=0.1, gamma=[1, 3], fls=[None, basis],
                                theta0=[0, 0.2], lambda0=[0.1, 0.2], root_mode="smooth", root_eps=0.05,
                                phi_max=0.0, quantizer=QuantizerSpec("none", 0.01, 0.1)), 2) for _ in range(3)]
    plant = StrictFeedbackPlant(2, [3], f=lambda t, x: np.stack([f1(x[:, 0]), -x[:, 0] * np.sin(x[:, 1])], 1),
                                d=lambda t, x: np.stack([np.zeros(len(x)), 0.02 * np.cos(0.5 * t) + 0 * x[:, 0]], 1))
    ref = Reference(offset=0.5, amplitude=0.3, omega=0.5)
    x = np.array([[0.6, 0.45], [0.65, 0.6], [0.75, 0.6]])
    dt, steps = 1e-3, 1500
    alpha = np.zeros((steps, 3))
    K = np.zeros((steps, 3))
    unknown = np.zeros((steps, 3))
    for k in range(steps):
        t = k * dt
        yr = ref.derivatives(t, 2)
        u = np.zeros(3)
        for i, a in enumerate(agents):
            args = (x[i], x[nb[i]], A[i, nb[i]], mu[i], yr)
            r = a.eval(*args)
            alpha[k, i], K[k, i] = r["alpha"][0], r["K"][0]
            # the partials of alpha_1 that multiply the unknown f_1, by central differences
            h = 1e-6
            unk = 0.0
            for who in [i] + nb[i]:
                xp, xm = x.copy(), x.copy()
                xp[who, 0] += h
                xm[who, 0] -= h
                ap = a.eval(xp[i], xp[nb[i]], A[i, nb[i]], mu[i], yr)["alpha"][0]
                am = a.eval(xm[i], xm[nb[i]], A[i, nb[i]], mu[i], yr)["alpha"][0]
                unk += (ap - am) / (2 * h) * f1(x[who, 0])
            unknown[k, i] = unk
            u[i] = a.step(*args, dt=dt)["qu"]
        x = plant.advance(t, dt, 1, x, u)
    dadt = (alpha[2:] - alpha[:-2]) / (2 * dt)
    mid = slice(1, -1)
    known = K[mid] + unknown[mid]
    scale = np.abs(K[mid]) + np.abs(unknown[mid]) + 1e-3
    err = np.abs(dadt - known) / scale
    # O(dt) from the Euler update of lambda_1 between samples; the unknown part is large
    assert np.max(err) < 5e-3, np.max(err)
    assert np.max(np.abs(unknown[mid])) > 0.05  # the check is not vacuous
    # and without the unknown part it would fail
    assert np.max(np.abs(dadt - K[mid]) / scale) > 0.05
