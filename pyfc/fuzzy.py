"""Normalized Gaussian fuzzy basis (wraps fc_fuzzy)."""
from __future__ import annotations

import numpy as np

from ._arrays import real_array
from ._core import ffi, lib
from ._status import check

MAX_INPUTS = lib.FC_MAX_FLS_INPUTS
MAX_RULES = lib.FC_MAX_RULES


class FuzzyBasis:
    """phi_w(x) = prod_k mu_wk(x_k) / sum_v prod_k mu_vk(x_k), Gaussian mu.

    centres, sigmas: (n_rules, n_inputs); mu_wk(x) = exp(-(x - c_wk)^2 / (2 sigma_wk^2)).
    """

    def __init__(self, centres, sigmas):
        c = real_array(centres, "centres", (None, None))
        s = real_array(sigmas, "sigmas", (None, None))
        if s.shape != c.shape:
            raise ValueError(f"sigmas must have the shape of centres {c.shape}, got {s.shape}")
        self.n_rules, self.n_inputs = c.shape
        self._c_struct = ffi.new("fc_fuzzy *")
        status = lib.fc_fuzzy_init(
            self._c_struct, self.n_inputs, self.n_rules,
            ffi.from_buffer("fc_real[]", c), ffi.from_buffer("fc_real[]", s),
        )
        check(status, f"FuzzyBasis(n_rules={self.n_rules}, n_inputs={self.n_inputs})")
        self.centres, self.sigmas = c, s

    @classmethod
    def grid(cls, centres_per_rule, sigma: float, n_inputs: int) -> "FuzzyBasis":
        """The paper's layout: rule w applies the same MF (centre c_w, width sigma) to every input."""
        c = np.repeat(np.asarray(centres_per_rule, dtype=np.float64)[:, None], n_inputs, axis=1)
        return cls(c, np.full_like(c, float(sigma)))

    def eval(self, x) -> tuple[np.ndarray, np.ndarray]:
        """(phi, jac): phi (n_rules,), jac (n_rules, n_inputs) with jac[w, k] = d phi_w / d x_k."""
        xv = real_array(x, "x", (self.n_inputs,))
        phi = np.empty(self.n_rules)
        jac = np.empty((self.n_rules, self.n_inputs))
        status = lib.fc_fuzzy_eval(
            self._c_struct, ffi.from_buffer("fc_real[]", xv),
            ffi.from_buffer("fc_real[]", phi), ffi.from_buffer("fc_real[]", jac),
        )
        check(status, "FuzzyBasis.eval(x)")
        return phi, jac
