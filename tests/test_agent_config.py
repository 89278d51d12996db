"""AgentConfig / Agent validation: every bad parameter is a ValueError naming it.

Configuration errors come from _fill_config (Python) or fc_agent_init (C, whose
status message and name end up in the ValueError); step-time errors from
fc_agent_step. A failing step must leave the agent's estimates untouched.
"""
import math

import numpy as np
import pytest

from pyfc import FuzzyBasis
from pyfc._core import ffi, lib
from pyfc._status import check
from pyfc.agent import Agent, AgentConfig, QuantizerSpec, _fill_config
from pyfc.graph import Graph
from pyfc.network import Controllers

NAN = math.nan
CENTRES = [2.0, 1.0, 0.0, -1.0, -2.0]


def config(**over) -> AgentConfig:
    """A valid second-order agent (like the paper's Example 1) with a basis at step 2."""
    kw = dict(order=2, c=[0.15, 0.05], m=0.5, p=0.1, powers=[3], gamma=[1.0, 3.0], chi=0.01, eta=1.0,
              eps_bar=0.01, kappa=0.01, fls=[None, FuzzyBasis.grid(CENTRES, 2.0, 2)], theta0=[0.0, 0.2],
              lambda0=[0.0, 0.2], quantizer=QuantizerSpec("hysteresis", 0.01, 0.1))
    kw.update(over)
    return AgentConfig(**kw)


def config3(**over) -> AgentConfig:
    kw = dict(order=3, c=[0.05, 0.04, 0.03], m=0.4, p=0.1, powers=[3, 3],
              fls=[None, None, FuzzyBasis.grid(CENTRES, 2.0, 3)], theta0=[0, 0, 0.2])
    kw.update(over)
    return AgentConfig(**kw)


GOOD = dict(x=[0.6, 0.45], x_nb=[[0.65, 0.6]], a_nb=[1.0], mu=1.0, yr=[2.0, 0.0, 0.0])


def test_base_config_is_valid_and_steps():
    agent = Agent(config(), 1)
    out = agent.step(**GOOD, dt=0.01)
    assert np.isfinite(out["u"]) and np.isfinite(out["qu"])


# (overrides, n_slots, regex the message must match, C status name or None for a Python-side check)
BAD_CONFIGS = [
    pytest.param(dict(order=0), 1, r"order", None, id="order-0"),
    pytest.param(dict(order=5), 1, r"order", None, id="order-5"),
    pytest.param(dict(powers=[2]), 1, r"powers", "FC_E_AGENT_POWER", id="power-even"),
    pytest.param(dict(powers=[0]), 1, r"powers", "FC_E_AGENT_POWER", id="power-0"),
    pytest.param(dict(powers=[11]), 1, r"powers", "FC_E_AGENT_POWER", id="power-11"),
    pytest.param(dict(powers=[-3]), 1, r"powers", "FC_E_AGENT_POWER", id="power-negative"),
    pytest.param(dict(powers=[3, 3]), 1, r"powers", None, id="powers-too-many"),
    pytest.param(dict(powers=[]), 1, r"powers", None, id="powers-too-few"),
    pytest.param(dict(c=[0.0, 0.05]), 1, r"gains c_1\.\.c_n", "FC_E_AGENT_C", id="c-zero"),
    pytest.param(dict(c=[0.15, -0.05]), 1, r"gains c_1\.\.c_n", "FC_E_AGENT_C", id="c-negative"),
    pytest.param(dict(c=[NAN, 0.05]), 1, r"gains c_1\.\.c_n", "FC_E_AGENT_C", id="c-nan"),
    pytest.param(dict(c=[math.inf, 0.05]), 1, r"gains c_1\.\.c_n", "FC_E_AGENT_C", id="c-inf"),
    pytest.param(dict(m=0.0), 1, r"gain m\b", "FC_E_AGENT_M", id="m-zero"),
    pytest.param(dict(m=-0.5), 1, r"gain m\b", "FC_E_AGENT_M", id="m-negative"),
    pytest.param(dict(p=0.0), 1, r"gain p\b", "FC_E_AGENT_P", id="p-zero"),
    pytest.param(dict(p=-1.0), 1, r"gain p\b", "FC_E_AGENT_P", id="p-negative"),
    pytest.param(dict(gamma=[1.0, 0.0]), 1, r"gamma", "FC_E_AGENT_GAMMA", id="gamma-zero"),
    pytest.param(dict(gamma=[-1.0, 3.0]), 1, r"gamma", "FC_E_AGENT_GAMMA", id="gamma-negative"),
    pytest.param(dict(gamma_nb=[1.0, 0.0]), 1, r"gamma_nb", "FC_E_AGENT_GAMMA", id="gamma_nb-zero"),
    pytest.param(dict(chi=0.0), 1, r"chi", "FC_E_AGENT_CHI", id="chi-zero"),
    pytest.param(dict(chi=[0.01, -0.01]), 1, r"chi", "FC_E_AGENT_CHI", id="chi-negative"),
    pytest.param(dict(eta=0.0), 1, r"eta", "FC_E_AGENT_ETA", id="eta-zero"),
    pytest.param(dict(eta=[1.0, -1.0]), 1, r"eta", "FC_E_AGENT_ETA", id="eta-negative"),
    pytest.param(dict(eps_bar=-0.01), 1, r"eps_bar", "FC_E_AGENT_EPS_BAR", id="eps_bar-negative"),
    pytest.param(dict(eps_bar=[0.0, NAN]), 1, r"eps_bar", "FC_E_AGENT_EPS_BAR", id="eps_bar-nan"),
    pytest.param(dict(kappa=0.0), 1, r"kappa", "FC_E_AGENT_KAPPA", id="kappa-zero"),
    pytest.param(dict(kappa=-0.01), 1, r"kappa", "FC_E_AGENT_KAPPA", id="kappa-negative"),
    pytest.param(dict(delta=1.0), 1, r"delta", "FC_E_AGENT_DELTA", id="delta-1"),
    pytest.param(dict(delta=1.5), 1, r"delta", "FC_E_AGENT_DELTA", id="delta-above-1"),
    pytest.param(dict(delta=-0.1), 1, r"delta", "FC_E_AGENT_DELTA", id="delta-negative"),
    pytest.param(dict(delta=0.05), 1, r"delta.*quantizer's delta", "FC_E_AGENT_DELTA",
                 id="delta-below-quantizer"),
    pytest.param(dict(root_mode="cubic"), 1, r"root_mode", None, id="root_mode-invalid"),
    pytest.param(dict(root_mode="smooth", root_eps=0.0), 1, r"root_eps", "FC_E_AGENT_ROOT_EPS",
                 id="root_eps-zero-smooth"),
    pytest.param(dict(root_mode="smooth", root_eps=-1e-3), 1, r"root_eps", "FC_E_AGENT_ROOT_EPS",
                 id="root_eps-negative-smooth"),
    pytest.param(dict(phi_max=-1.0), 1, r"phi_max", "FC_E_AGENT_PHI_MAX", id="phi_max-negative"),
    pytest.param(dict(phi_max=NAN), 1, r"phi_max", "FC_E_AGENT_PHI_MAX", id="phi_max-nan"),
    pytest.param(dict(fls=[None, FuzzyBasis.grid(CENTRES, 2.0, 1)]), 1, r"fls\[1\].*2 inputs", None,
                 id="fls-step2-with-1-input"),
    pytest.param(dict(fls=[FuzzyBasis.grid(CENTRES, 2.0, 2), None]), 1, r"fls\[0\].*1 inputs", None,
                 id="fls-step1-with-2-inputs"),
    pytest.param(dict(fls=[None]), 1, r"fls", None, id="fls-wrong-count"),
    pytest.param(dict(theta0=[0.0, NAN]), 1, r"theta0", "FC_E_AGENT_THETA0", id="theta0-nan"),
    pytest.param(dict(theta0=[0.0, [0.2, 0.2, NAN, 0.2, 0.2]]), 1, r"theta0", "FC_E_AGENT_THETA0",
                 id="theta0-one-rule-nan"),
    pytest.param(dict(theta0=[0.0]), 1, r"theta0", None, id="theta0-wrong-count"),
    pytest.param(dict(lambda0=[NAN, 0.2]), 1, r"lambda0", "FC_E_AGENT_LAMBDA0", id="lambda0-nan"),
    pytest.param(dict(lambda0=[0.0, math.inf]), 1, r"lambda0", "FC_E_AGENT_LAMBDA0", id="lambda0-inf"),
    pytest.param({}, lib.FC_MAX_NEIGHBOURS + 1, r"neighbours", None, id="too-many-slots"),
    pytest.param({}, -1, r"neighbours", None, id="negative-slots"),
    pytest.param(dict(c=[0.1, 0.1, 0.1]), 1, r"\bc must have one value per step", None, id="c-wrong-length"),
    pytest.param(dict(chi=[0.01]), 1, r"chi must have one value per step", None, id="chi-wrong-length"),
    pytest.param(dict(lambda0=[0, 0, 0]), 1, r"lambda0 must have one value per step", None,
                 id="lambda0-wrong-length"),
    pytest.param(dict(c=None), 1, r"\bc is required", None, id="c-missing"),
    pytest.param(dict(quantizer=QuantizerSpec("cubic")), 1, r"quantizer\.kind", None, id="quantizer-kind"),
    pytest.param(dict(quantizer=QuantizerSpec(u_min=0.0)), 1, r"u_min", "FC_E_QUANT_UMIN",
                 id="quantizer-u_min"),
]


@pytest.mark.parametrize("over, n_slots, pattern, status", BAD_CONFIGS)
def test_invalid_parameter_is_named(over, n_slots, pattern, status):
    with pytest.raises(ValueError, match=pattern) as info:
        Agent(config(**over), n_slots)
    if status is not None:
        # raised from fc_agent_init: the C status message, then its name
        text = str(info.value)
        assert f"[{status}]" in text
        assert ffi.string(lib.fc_status_message(getattr(lib, status))).decode() in text


def test_power_message_states_the_bound():
    with pytest.raises(ValueError, match=rf"1\.\.{lib.FC_MAX_POWER}\b"):
        Agent(config(powers=[11]), 1)


def test_boundaries_that_are_allowed_and_root_eps_always_checked():
    Agent(config(powers=[lib.FC_MAX_POWER]), 1)
    # root_eps also serves the exact root, at alphabar = 0 exactly (docs/controller.md)
    with pytest.raises(ValueError, match="root_eps"):
        Agent(config(root_mode="exact", root_eps=0.0), 1)
    Agent(config(root_mode="smooth", root_eps=1e-3), 1)
    Agent(config(eps_bar=0.0, phi_max=0.0), 1)  # the boundaries that are allowed
    Agent(config(delta=0.1), 1)  # equal to the quantizer's
    Agent(config(delta=0.05, quantizer=QuantizerSpec("none", 0.01, 0.1)), 1)  # no quantizer to cover
    Agent(config(), lib.FC_MAX_NEIGHBOURS)


@pytest.mark.parametrize("field, value, status, pattern", [
    ("order", 0, "FC_E_AGENT_ORDER", rf"order n must be in 1\.\.{lib.FC_MAX_ORDER}"),
    ("order", lib.FC_MAX_ORDER + 1, "FC_E_AGENT_ORDER", rf"order n must be in 1\.\.{lib.FC_MAX_ORDER}"),
    ("n_slots", lib.FC_MAX_NEIGHBOURS + 1, "FC_E_AGENT_SLOTS", rf"n_slots must be in 0\.\.{lib.FC_MAX_NEIGHBOURS}"),
    ("n_slots", -1, "FC_E_AGENT_SLOTS", rf"n_slots must be in 0\.\.{lib.FC_MAX_NEIGHBOURS}"),
])
def test_c_core_rejects_order_and_slots_itself(field, value, status, pattern):
    """The Python pre-checks are not the only guard: fc_agent_init refuses them too."""
    c = _fill_config(config(), 1)
    setattr(c, field, value)
    a = ffi.new("fc_agent *")
    st = lib.fc_agent_init(a, c)
    assert st == getattr(lib, status)
    with pytest.raises(ValueError, match=pattern):
        check(st, "AgentConfig")


def test_bool_and_float_order_are_type_errors():
    with pytest.raises(TypeError, match="order"):
        Agent(config(order=2.0), 1)
    with pytest.raises(TypeError, match="order"):
        Agent(config(order=True), 1)
    with pytest.raises(TypeError, match=r"powers\[0\]"):
        Agent(config(powers=[3.0]), 1)


# ------------------------------------------------------------------ step time

BAD_STEPS = [
    pytest.param(dict(x=[NAN, 0.45]), 0.01, r"NaN", id="x-nan"),
    pytest.param(dict(x=[0.6, math.inf]), 0.01, r"NaN or infinite", id="x-inf"),
    pytest.param(dict(x_nb=[[0.65, NAN]]), 0.01, r"NaN", id="x_nb-nan"),
    pytest.param(dict(yr=[NAN, 0.0, 0.0]), 0.01, r"NaN", id="yr-nan-pinned"),
    pytest.param(dict(a_nb=[-1.0]), 0.01, r"neighbour weights", id="weight-negative"),
    pytest.param(dict(a_nb=[NAN]), 0.01, r"neighbour weights", id="weight-nan"),
    pytest.param(dict(mu=-1.0), 0.01, r"pinning gain mu", id="mu-negative"),
    pytest.param(dict(mu=NAN), 0.01, r"pinning gain mu", id="mu-nan"),
    pytest.param({}, 0.0, r"\bdt must be", id="dt-zero"),
    pytest.param({}, -0.01, r"\bdt must be", id="dt-negative"),
    pytest.param({}, NAN, r"\bdt must be", id="dt-nan"),
    pytest.param(dict(x=[0.6, 0.45, 0.1]), 0.01, r"\bx must have shape \(2\)", id="x-shape"),
    pytest.param(dict(x=[[0.6, 0.45]]), 0.01, r"\bx must have shape \(2\)", id="x-2d"),
    pytest.param(dict(x_nb=[0.65, 0.6]), 0.01, r"x_nb must have shape", id="x_nb-shape"),
    pytest.param(dict(a_nb=[1.0, 1.0]), 0.01, r"a_nb must have shape", id="a_nb-shape"),
    pytest.param(dict(yr=[2.0, 0.0]), 0.01, r"yr must have shape", id="yr-shape"),
]


def _args(**over):
    args = dict(GOOD)
    args.update(over)
    return args


@pytest.mark.parametrize("over, dt, pattern", BAD_STEPS)
def test_step_rejects_bad_input(over, dt, pattern):
    agent = Agent(config(), 1)
    with pytest.raises(ValueError, match=pattern):
        agent.step(**_args(**over), dt=dt)


@pytest.mark.parametrize("over", [dict(x="ab"), dict(x=np.array([0.6 + 1j, 0.45])), dict(yr=[{}, 0.0, 0.0])],
                         ids=["x-text", "x-complex", "yr-object"])
def test_step_rejects_non_real_input(over):
    agent = Agent(config(), 1)
    before = _estimates(agent)
    name = next(iter(over))
    with pytest.raises(TypeError, match=rf"\b{name} must be an array of real numbers"):
        agent.step(**_args(**over), dt=0.01)
    after = _estimates(agent)
    assert all(np.array_equal(b, a) for b, a in zip(before, after))


def test_results_do_not_change_with_the_next_step():
    agent = Agent(config(), 1)
    first = agent.step(**_args(), dt=0.01)
    kept = {k: np.copy(v) for k, v in first.items() if isinstance(v, np.ndarray)}
    agent.step(**_args(x=[0.1, -0.2]), dt=0.01)
    for k, v in kept.items():
        assert np.array_equal(first[k], v), k


def test_unpinned_agent_ignores_nan_reference():
    agent = Agent(config(), 1)
    out = agent.step(**_args(mu=0.0, yr=[NAN, NAN, NAN]), dt=0.01)
    assert np.isfinite(out["u"])


def test_eval_rejects_nan_state_too():
    agent = Agent(config(), 1)
    with pytest.raises(ValueError, match="NaN"):
        agent.eval(**_args(x=[NAN, 0.0]))


def _estimates(agent):
    return agent.lam.copy(), agent.theta(2).copy(), agent.theta_nb(0, 2).copy()


@pytest.mark.parametrize("over, dt, pattern", [p for p in BAD_STEPS if p.id in
                                               ("x-nan", "x_nb-nan", "weight-negative", "mu-negative",
                                                "dt-zero", "yr-nan-pinned", "x-shape")])
def test_failed_step_leaves_agent_unchanged(over, dt, pattern):
    agent, twin = Agent(config(), 1), Agent(config(), 1)
    for k in range(5):  # move the estimates away from their initial values
        x = [0.6 + 0.01 * k, 0.45 - 0.02 * k]
        agent.step(**_args(x=x), dt=0.01)
        twin.step(**_args(x=x), dt=0.01)
    lam0, th0, thb0 = _estimates(agent)
    assert not np.array_equal(lam0, [0.0, 0.2]), "the estimates should have moved"
    assert not np.allclose(th0, 0.2)

    with pytest.raises(ValueError, match=pattern):
        agent.step(**_args(**over), dt=dt)

    lam1, th1, thb1 = _estimates(agent)
    np.testing.assert_array_equal(lam1, lam0)
    np.testing.assert_array_equal(th1, th0)
    np.testing.assert_array_equal(thb1, thb0)
    # and the quantizer state too: the next good step matches a twin that never failed
    a = agent.step(**_args(x=[0.7, 0.3]), dt=0.01)
    b = twin.step(**_args(x=[0.7, 0.3]), dt=0.01)
    assert (a["u"], a["qu"]) == (b["u"], b["qu"])
    np.testing.assert_array_equal(agent.lam, twin.lam)
    np.testing.assert_array_equal(agent.theta(2), twin.theta(2))


# ------------------------------------------------------------------ network

TRIANGLE = Graph([[0, 1, 1], [1, 0, 1], [1, 1, 0]], [1, 0, 0])


def test_network_of_one_order_is_accepted():
    ctrl = Controllers([config(), config(), config()], TRIANGLE)
    assert ctrl.order == 2 and ctrl.n_agents == 3


def test_network_mixing_orders_is_rejected():
    with pytest.raises(ValueError, match=r"one order.*\[2, 3\]"):
        Controllers([config(), config(), config3()], TRIANGLE)


def test_network_needs_one_config_per_agent():
    with pytest.raises(ValueError, match="one AgentConfig per agent"):
        Controllers([config(), config()], TRIANGLE)


def test_network_names_the_failing_agent_configuration():
    with pytest.raises(ValueError, match=r"agent 3 configuration.*kappa"):
        Controllers([config(), config(), config(kappa=-1.0)], TRIANGLE)


def test_network_step_rejects_nan_and_names_the_agent():
    ctrl = Controllers([config(), config(), config()], TRIANGLE)
    x = np.array([[0.6, 0.45], [0.65, 0.6], [0.75, 0.6]])
    ctrl.step(x, [2.0, 0.0, 0.0], 0.01)
    lam, theta = ctrl.lam(), ctrl.theta()
    x[1, 0] = NAN
    # agent 1 reads agent 2's state as a neighbour, so it is the first to fail
    with pytest.raises(ValueError, match=r"network step \(agent 1\).*NaN"):
        ctrl.step(x, [2.0, 0.0, 0.0], 0.01)
    np.testing.assert_array_equal(ctrl.lam(), lam)
    np.testing.assert_array_equal(ctrl.theta(), theta)
    with pytest.raises(ValueError, match=r"\bx must have shape \(3, 2\)"):
        ctrl.step(np.zeros((3, 3)), [2.0, 0.0, 0.0], 0.01)
