"""pyfc: adaptive fuzzy leader-following consensus control with quantized inputs.

The numerics live in a portable C99 core (``c_core/``, compiled into
``pyfc._core``); this package wraps it and adds plants, simulation and tools.
"""
from .fuzzy import FuzzyBasis
from .quantizer import Quantizer, QuantizerRangeError, rho_from_delta

__version__ = "0.1.0"
__all__ = ["FuzzyBasis", "Quantizer", "QuantizerRangeError", "rho_from_delta", "__version__"]
