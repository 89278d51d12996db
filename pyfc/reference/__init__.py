"""Pure-numpy reference implementations: the independent oracle for the C core.

Written from the definitions (not from the C code) and kept simple rather
than fast.
"""
from .fuzzy import fuzzy_basis
from .quantizer import QuantizerRef

__all__ = ["fuzzy_basis", "QuantizerRef"]
