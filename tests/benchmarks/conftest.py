"""Shared set-up of the benchmarks (run with `pytest tests/benchmarks --benchmark-only`)."""
import pytest

from pyfc import scenario
from pyfc.bench import STEP_SCENARIOS, StepCase


@pytest.fixture(scope="session", params=sorted(STEP_SCENARIOS), ids=lambda n: f"n{n}")
def step_case(request):
    """Agent 1 of example1 (n = 2), example2 (n = 3) or order4-ring (n = 4) at its initial state."""
    return StepCase.load(STEP_SCENARIOS[request.param])


@pytest.fixture(scope="session")
def example1():
    return scenario.load("example1")
