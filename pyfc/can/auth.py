"""Authenticated frames (AUTOSAR SecOC style; the C core's fc_secoc, docs/can.md
"Authentication"): the key, where it may come from, and the C instance.

The key is 16 bytes (AES-128), given as 32 hex digits in a file (`--auth-key
FILE`; whitespace and newlines are tolerated, nothing else) or in the environment
variable PYFC_AUTH_KEY. Never in a scenario, never in a log: an Auth prints as
its MAC length only, and the SIL passes the key to its agent processes through
their environment, not through the configuration files it writes.
"""
from __future__ import annotations

import os
import re
import string

from .._core import lib

ENV = "PYFC_AUTH_KEY"
MAC_MIN, MAC_MAX, MAC_DEFAULT = lib.FC_SECOC_MAC_MIN, lib.FC_SECOC_MAC_MAX, lib.FC_SECOC_MAC_DEFAULT
RULE = "the 16-byte AES-128 key as 32 hex digits (whitespace and newlines allowed, nothing else)"
_HEX = set(string.hexdigits)


def parse_key(text: str, source: str) -> bytes:
    """The key in `text` (32 hex digits, whitespace tolerated); ValueError naming `source` and the rule,
    never quoting the text (it may be a key)."""
    if not isinstance(text, str):
        raise TypeError(f"{source}: the key must be text ({RULE}), got {type(text).__name__}")
    digits = re.sub(r"\s+", "", text)
    if not set(digits) <= _HEX:
        raise ValueError(f"{source}: must hold {RULE}; found a character that is not a hex digit")
    if len(digits) != 32:
        raise ValueError(f"{source}: must hold {RULE}; found {len(digits)} hex digits")
    return bytes.fromhex(digits)


def load_key_file(path: str) -> bytes:
    try:
        with open(path, encoding="ascii", errors="strict") as f:
            text = f.read(4096)
    except UnicodeDecodeError:
        raise ValueError(f"auth key file {path}: must hold {RULE}; found a byte that is not ASCII") from None
    except OSError as exc:
        raise ValueError(f"auth key file {path}: cannot read it ({exc.strerror})") from None
    return parse_key(text, f"auth key file {path}")


def key_from_env(env=None) -> bytes | None:
    """The key in PYFC_AUTH_KEY, or None when it is not set."""
    text = (os.environ if env is None else env).get(ENV)
    return None if text is None else parse_key(text, f"environment variable {ENV}")


def check_mac_bytes(mac_bytes) -> int:
    if isinstance(mac_bytes, bool) or not isinstance(mac_bytes, int) or not MAC_MIN <= mac_bytes <= MAC_MAX:
        raise ValueError(f"auth mac_bytes (the truncated MAC's length) must be an integer in {MAC_MIN}..{MAC_MAX}, "
                         f"got {mac_bytes!r}")
    return mac_bytes


class Auth:
    """A key and a MAC length; .secoc(be) is the C instance (fc_secoc) in a backend's module."""

    def __init__(self, key: bytes, mac_bytes: int = MAC_DEFAULT):
        if not isinstance(key, (bytes, bytearray)) or len(key) != 16:
            raise ValueError("auth key must be 16 bytes (AES-128)")
        self._key = bytes(key)
        self.mac_bytes = check_mac_bytes(mac_bytes)
        self._secoc = {}

    def __repr__(self) -> str:  # never the key
        return f"Auth(AES-128-CMAC, mac_bytes={self.mac_bytes})"

    def describe(self) -> dict:
        return {"mac": "AES-128-CMAC", "mac_bytes": self.mac_bytes}

    def env(self) -> dict:
        """The environment entry that hands the key to a child process."""
        return {ENV: self._key.hex()}

    def secoc(self, be):
        s = self._secoc.get(be.real)
        if s is None:
            s = be.ffi.new("fc_secoc *")
            st = be.lib.fc_secoc_init(s, self._key, self.mac_bytes)
            if st != lib.FC_OK:
                from .._status import message, name
                raise ValueError(f"auth: {message(st)} [{name(st)}]")
            self._secoc[be.real] = s
        return s


def resolve(requested: int | None, key_file: str | None, env=None) -> Auth | None:
    """The run's Auth: requested is the scenario's or the CLI's mac_bytes (None: not asked for).
    --auth-key FILE alone turns authentication on (with the default MAC length)."""
    if key_file is not None:
        return Auth(load_key_file(key_file), MAC_DEFAULT if requested is None else requested)
    if requested is None:
        return None
    key = key_from_env(env)
    if key is None:
        raise ValueError(f"authenticated frames were asked for ([can] auth), but no key was given: pass "
                         f"--auth-key FILE or set {ENV} ({RULE})")
    return Auth(key, requested)
