"""The plants against their formulas (docs/plant.md, the paper's Examples 1 and 2,
order4-ring.toml's model), written here in numpy rather than taken from the code, and
RK4's order of convergence: halving the step divides the error by ~2^4."""
import numpy as np
import pytest

from pyfc import scenario
from pyfc.plants import ExamplePlant, StrictFeedbackPlant

RNG = np.random.default_rng(20250611)


def draws(n, N=3, trials=50):
    for _ in range(trials):
        yield RNG.uniform(0, 200), RNG.uniform(-2, 2, (N, n)), RNG.uniform(-5, 5, N)


def example1(t, x, u, A, w):
    x1, x2 = x[:, 0], x[:, 1]
    return np.stack([x2 ** 3, u - x1 * np.sin(x2) + A * np.cos(w * t)], axis=1)


def example2(t, x, u, A, w):
    x2, x3 = x[:, 1], x[:, 2]
    return np.stack([x2 ** 3, x3 ** 3, u - np.sin(x2) - 0.1 * x3 + A * np.cos(w * t)], axis=1)


def order4_ring(t, x, u):
    x1, x2, x3, x4 = x.T
    return np.stack([x2, x3, x4, u - 0.5 * x1 * np.cos(x2) - 0.2 * x4 + 0.1 * np.sin(x1) + 0.02 * np.cos(0.05 * t)],
                    axis=1)


@pytest.mark.parametrize("name, formula, A, w", [("example1", example1, 0.02, 0.005),
                                                 ("example2", example2, 0.01, 0.005)])
def test_the_example_scenarios_rates_are_the_papers_formulas(name, formula, A, w):
    """The scenario's plant (its A and omega wired from the TOML) and a large disturbance."""
    n = 2 if name == "example1" else 3
    for plant, amp, om in ((scenario.load(name).plant, A, w), (ExamplePlant(name, 3, 0.7, 1.3), 0.7, 1.3)):
        for t, x, u in draws(n):
            np.testing.assert_allclose(plant.deriv(t, x, u), formula(t, x, u, amp, om), rtol=1e-14, atol=1e-14)


def test_order4_ring_rates_are_its_model_in_c_and_in_numpy():
    plant = scenario.load("order4-ring").plant
    twin = plant.numpy_twin()
    for t, x, u in draws(4, N=6):
        want = order4_ring(t, x, u)
        np.testing.assert_allclose(plant.deriv(t, x, u), want, rtol=1e-14, atol=1e-14)
        np.testing.assert_allclose(twin.deriv(t, x, u), want, rtol=1e-14, atol=1e-14)


def test_strict_feedback_powers_and_terms_by_position():
    """x_k' = x_{k+1}^{p_k} + f_k + d_k with distinct powers and a term at every k."""
    f = ["x1", "-x2*x1", "sin(x3)"]
    d = ["0.5*cos(t)", "0", "-0.25*t"]
    plant = StrictFeedbackPlant.from_expressions(3, [3, 5], f, d, 4)
    for t, x, u in draws(3, N=4):
        x1, x2, x3 = x.T
        want = np.stack([x2 ** 3 + x1 + 0.5 * np.cos(t), x3 ** 5 - x2 * x1, u + np.sin(x3) - 0.25 * t], axis=1)
        np.testing.assert_allclose(plant.deriv(t, x, u), want, rtol=1e-13, atol=1e-13)


# -- RK4: x1' = x2, x2' = u - x1 + cos(2 t) has x1 = u - cos(2t)/3 + a cos t + x2(0) sin t

def oscillator_solution(x0, u, t):
    a = x0[:, 0] - u + 1 / 3
    return np.stack([u - np.cos(2 * t) / 3 + a * np.cos(t) + x0[:, 1] * np.sin(t),
                     2 * np.sin(2 * t) / 3 - a * np.sin(t) + x0[:, 1] * np.cos(t)], axis=1)


def oscillator_plants():
    c = StrictFeedbackPlant.from_expressions(2, [1], ["0", "-x1"], ["0", "cos(2*t)"], 3)
    return {"c": c, "numpy": c.numpy_twin(),
            "callables": StrictFeedbackPlant(2, [1], f=lambda t, x: np.stack([0 * x[:, 0], -x[:, 0]], axis=1),
                                             d=lambda t, x: np.stack([0 * x[:, 0], np.cos(2 * t) + 0 * x[:, 0]],
                                                                     axis=1))}


@pytest.mark.parametrize("which", ["c", "numpy", "callables"])
def test_rk4_is_fourth_order(which):
    plant = oscillator_plants()[which]
    x0 = np.array([[0.5, -0.3], [1.0, 0.2], [-0.7, 0.9]])
    u = np.array([0.25, -1.0, 0.5])
    T, t0 = 2.0, 0.0
    exact = oscillator_solution(x0, u, T)
    errors = [np.abs(plant.advance(t0, T, s, x0.copy(), u) - exact).max() for s in (10, 20, 40, 80)]
    ratios = np.array(errors[:-1]) / np.array(errors[1:])
    assert np.all((ratios > 14.5) & (ratios < 17.5)), ratios
    # and over successive calls (the stage times start at each call's t)
    x = x0.copy()
    for k in range(40):
        x = plant.advance(k * 0.05, 0.05, 1, x, u)
    assert np.abs(x - exact).max() == pytest.approx(errors[2], rel=0.05)


def test_rk4_on_example1_against_a_fine_reference():
    plant = ExamplePlant("example1", 3, 0.5, 2.0)
    x0 = np.array([[0.5, -0.3], [1.0, 0.2], [-0.7, 0.9]])
    u = np.array([0.25, -1.0, 0.5])
    ref = plant.advance(3.0, 2.0, 20480, x0.copy(), u)
    errors = [np.abs(plant.advance(3.0, 2.0, s, x0.copy(), u) - ref).max() for s in (40, 80, 160, 320)]
    ratios = np.array(errors[:-1]) / np.array(errors[1:])
    assert np.all((ratios > 14.5) & (ratios < 17.5)), ratios
