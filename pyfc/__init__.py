"""pyfc: adaptive fuzzy leader-following consensus control with quantized inputs.

The numerics live in a portable C99 core (``c_core/``, compiled into
``pyfc._core``); this package wraps it and adds plants, simulation and tools.
"""
import importlib.util as _util
import os as _os

if _util.find_spec(f"{__name__}._core") is None:  # the source checkout's pyfc/, without the build
    raise ImportError(f"pyfc's C extension pyfc._core is not built here ({_os.path.dirname(__file__)}): "
                      "`pip install .` and run from outside the checkout, or build it in place with "
                      "`python setup.py build_ext --inplace`")

from .fuzzy import FuzzyBasis
from .quantizer import Quantizer, QuantizerRangeError, rho_from_delta

__version__ = "0.1.0"
__all__ = ["FuzzyBasis", "Quantizer", "QuantizerRangeError", "rho_from_delta", "__version__"]
