"""C status codes to Python exceptions."""
from __future__ import annotations

from ._core import ffi, lib


def message(status: int) -> str:
    return ffi.string(lib.fc_status_message(status)).decode()


def name(status: int) -> str:
    return ffi.string(lib.fc_status_name(status)).decode()


class QuantizerRangeError(ValueError):
    """``|u|`` beyond the quantizer's top level (its code book has no level for it)."""


def check(status: int, context: str) -> None:
    """Raise ValueError (naming the rule from the C core) unless status is FC_OK."""
    if status == lib.FC_OK:
        return
    text = f"{context}: {message(status)} [{name(status)}]"
    if status == lib.FC_E_QUANT_RANGE:
        raise QuantizerRangeError(text)
    raise ValueError(text)
