"""Reference normalized Gaussian fuzzy basis and its Jacobian."""
from __future__ import annotations

import numpy as np


def fuzzy_basis(x, centres, sigmas) -> tuple[np.ndarray, np.ndarray]:
    """phi (M,) and jac (M, n), jac[w, k] = d phi_w / d x_k.

    mu_wk = exp(-(x_k - c_wk)^2 / (2 sigma_wk^2)); phi_w = prod_k mu_wk / sum_v prod_k mu_vk.
    Uses the log-sum-exp form so that the limit far from every centre is exact.
    """
    x = np.asarray(x, dtype=np.float64)
    c = np.asarray(centres, dtype=np.float64)
    s = np.asarray(sigmas, dtype=np.float64)
    z = -np.sum((x[None, :] - c) ** 2 / (2.0 * s**2), axis=1)  # log of each rule's product
    z -= z.max()
    w = np.exp(z)
    phi = w / w.sum()
    dz = -(x[None, :] - c) / s**2  # d log(prod_k mu_wk) / d x_k
    jac = phi[:, None] * (dz - phi @ dz)
    return phi, jac
