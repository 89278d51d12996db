"""Shape and dtype checks for arrays handed to the C core."""
from __future__ import annotations

import numpy as np


def _not_real(name: str, exc: Exception) -> TypeError:
    return TypeError(f"{name} must be an array of real numbers ({exc})")


def _wrong_shape(name: str, shape: tuple[int | None, ...], got: tuple[int, ...]) -> ValueError:
    want = "(" + ", ".join("any" if s is None else str(s) for s in shape) + ")"
    return ValueError(f"{name} must have shape {want}, got {got}")


# integer and floating kinds only: numpy would turn "0.15" into 0.15, True into 1.0 and drop
# the imaginary part of 1+2j, each silently
REAL_KINDS = "iuf"


def _odd_leaf(value, depth: int = 0):
    """The first leaf of a (nested) list that is not a real number, or None."""
    if isinstance(value, (list, tuple)) and depth < 64:
        for v in value:
            bad = _odd_leaf(v, depth + 1)
            if bad is not None:
                return bad
        return None
    if isinstance(value, np.ndarray):
        return None if value.dtype.kind in REAL_KINDS else value
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
        return value
    return None


def _kind(v) -> str:
    if isinstance(v, (bool, np.bool_)):
        return "a boolean"
    if isinstance(v, (complex, np.complexfloating)):
        return "a complex number"
    if isinstance(v, str):
        return "a string"
    if isinstance(v, np.ndarray):
        return f"an array of {v.dtype.name}"
    return type(v).__name__


def as_real(value, name: str) -> np.ndarray:
    """value as an array of integers or floats (any shape), without coercing strings, bools or
    complex numbers (TypeError naming `name` and the value)."""
    if isinstance(value, np.ndarray):
        if value.dtype.kind not in REAL_KINDS:
            raise TypeError(f"{name} must be an array of real numbers, got {_kind(value)}")
        return value
    bad = _odd_leaf(value)
    if bad is not None:
        raise TypeError(f"{name} must be an array of real numbers, got {_kind(bad)} ({bad!r:.40})")
    try:
        return np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError, OverflowError) as exc:  # ragged lists among others
        raise _not_real(name, exc) from None


def real_array(value, name: str, shape: tuple[int | None, ...] | None = None, dtype=np.float64) -> np.ndarray:
    """A C-contiguous copy of value (float64, or the dtype of a backend's fc_real), checked
    against shape (None = any length)."""
    src = as_real(value, name)
    try:
        arr = np.array(src, dtype=dtype, order="C", copy=True)
    except (TypeError, ValueError, OverflowError) as exc:
        raise _not_real(name, exc) from None
    if shape is not None:
        ok = arr.ndim == len(shape) and all(s is None or s == d for s, d in zip(shape, arr.shape))
        if not ok:
            raise _wrong_shape(name, shape, arr.shape)
    return arr


def load_into(dst: np.ndarray, value, name: str) -> None:
    """Copy value into the preallocated fc_real array dst (float64 or float32, rounded to
    nearest): real_array's checks, no allocation when value already is an array."""
    src = as_real(value, name)
    if src.shape != dst.shape:
        raise _wrong_shape(name, dst.shape, src.shape)
    try:
        np.copyto(dst, src, casting="same_kind")
    except TypeError as exc:
        raise _not_real(name, exc) from None


def finite(arr: np.ndarray, name: str) -> np.ndarray:
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite (no NaN or Inf)")
    return arr
