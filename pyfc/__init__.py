"""pyfc: adaptive fuzzy leader-following consensus control with quantized inputs.

The numerics live in a portable C99 core (``c_core/``, compiled into
``pyfc._core``); this package wraps it and adds plants, simulation and tools.

The public API is what ``pyfc.__all__`` lists (docs/api/, README "As a library"):
load a scenario or build a :class:`Network` in code, :func:`simulate` it or step it
tick by tick, the quantizers, the fuzzy bases and the CAN codec.
"""
import importlib.util as _util
import os as _os

if _util.find_spec(f"{__name__}._core") is None:  # the source checkout's pyfc/, without the build
    raise ImportError(f"pyfc's C extension pyfc._core is not built here ({_os.path.dirname(__file__)}): "
                      "`pip install .` and run from outside the checkout, or build it in place with "
                      "`python setup.py build_ext --inplace`")

from .agent import Agent, AgentConfig, QuantizerSpec
from .api import Network, ScenarioSource, Tick, load_scenario, simulate
from .can.encoding import Encoding, Group
from .fuzzy import FuzzyBasis
from .graph import Graph
from .network import Controllers
from .plants import ExamplePlant, StrictFeedbackPlant
from .quantizer import Quantizer, QuantizerRangeError, rho_from_delta
from .record import Result
from .reference_signal import Reference
from .scenario import Scenario, ScenarioError

__version__ = "0.1.0"

# the CAN codec imports python-can (a tenth of a second): loaded on first use, so that
# `import pyfc` and the CLI's commands without frames do not pay for it
_LAZY = {"Codec": "pyfc.can.codec", "Decoded": "pyfc.can.codec", "FrameError": "pyfc.can.codec"}


def __getattr__(name: str):
    if name in _LAZY:
        import importlib
        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'pyfc' has no attribute {name!r}")


def __dir__() -> list:
    return sorted(set(globals()) | set(_LAZY))

__all__ = [
    # scenarios and networks
    "load_scenario", "ScenarioSource", "Scenario", "ScenarioError", "Network", "Graph", "Reference",
    # agents and plants
    "AgentConfig", "QuantizerSpec", "Agent", "Controllers", "FuzzyBasis", "ExamplePlant", "StrictFeedbackPlant",
    # running
    "simulate", "Result", "Tick",
    # quantizers
    "Quantizer", "QuantizerRangeError", "rho_from_delta",
    # the CAN codec
    "Codec", "Encoding", "Group", "Decoded", "FrameError",
    "__version__",
]
