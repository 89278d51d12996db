#!/usr/bin/env python3
"""Write golden vectors for tests/golden_check.c from the numpy reference.

    python gen_golden.py OUT.h [--seed N]

The C header holds random fuzzy-basis problems (n = 1..4 inputs, M = 1..8
rules) and quantizer input sequences (random walks, sweeps, oscillations,
holds, threshold probes; every kind and reading; u_min and rho varied), each
with the reference outputs as repr-exact double literals ("%.17g"). It is a
build product (written into the build dir, never committed).

The reference is taken from the pyfc/reference/ next to this c_core/, so that
it is the same revision as the C being checked, whether or not pyfc (and its
compiled core) is installed; failing that, from an installed ``pyfc.reference``.
"""
from __future__ import annotations

import argparse
import importlib.util
import math
import pathlib
import sys

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[2]
MAX_N, MAX_M = 4, 8  # within FC_MAX_FLS_INPUTS, FC_MAX_RULES
SEQ_LEN = 240
KINDS = {"none": 0, "log": 1, "hysteresis": 2}
READINGS = {"relay": 0, "literal": 1}


def load_reference():
    init = ROOT / "pyfc" / "reference" / "__init__.py"
    if init.is_file():
        # a package of its own name: importing pyfc itself would need the compiled core
        spec = importlib.util.spec_from_file_location(
            "_pyfc_reference", init, submodule_search_locations=[str(init.parent)]
        )
        mod = importlib.util.module_from_spec(spec)
        sys.modules[spec.name] = mod
        spec.loader.exec_module(mod)
        return mod, str(init.parent)
    import pyfc.reference as mod  # noqa: E402  (installed copy)

    return mod, mod.__file__


def lit(x) -> str:
    x = float(x)
    if not math.isfinite(x):
        raise ValueError(f"non-finite golden value {x!r}")
    s = "%.17g" % x
    assert float(s) == x
    return s if any(ch in s for ch in ".en") else s + ".0"


def arr(values, size: int) -> str:
    values = [lit(v) for v in np.ravel(values)]
    assert len(values) <= size
    return "{" + ", ".join(values + ["0.0"] * (size - len(values))) + "}"


# ----------------------------------------------------------------- fuzzy
def fuzzy_cases(ref, rng):
    cases = []
    for i in range(400):
        n, m = int(rng.integers(1, MAX_N + 1)), int(rng.integers(1, MAX_M + 1))
        c = rng.uniform(-2.0, 2.0, (m, n))
        if i % 5 == 4:  # widths over four decades
            s = np.exp(rng.uniform(np.log(1e-2), np.log(1e2), (m, n)))
        else:
            s = rng.uniform(0.2, 2.0, (m, n))
        kind = i % 8
        if kind < 4:  # among the centres
            x = rng.uniform(-3.0, 3.0, n)
        elif kind == 4:  # exactly on a centre
            x = c[int(rng.integers(m))].copy()
        elif kind == 5:  # a duplicated rule: ties
            if m > 1:
                c[1], s[1] = c[0], s[0]
            x = rng.uniform(-3.0, 3.0, n)
        elif kind == 6:  # moderately far: some rules underflow
            x = rng.choice([-1.0, 1.0], n) * rng.uniform(5.0, 30.0, n)
        else:  # far from every centre
            x = rng.choice([-1.0, 1.0], n) * np.exp(rng.uniform(np.log(50.0), np.log(1e4), n))
        phi, jac = ref.fuzzy_basis(x, c, s)
        phi, jac = np.asarray(phi, np.float64), np.asarray(jac, np.float64)
        assert phi.shape == (m,) and jac.shape == (m, n)
        cases.append((n, m, x, c, s, phi, jac))
    return cases


# ------------------------------------------------------------- quantizer
QUANT_CONFIGS = [  # u_min, rho, n_levels
    (0.1, 0.5, 8),
    (1e-3, 0.9, 96),
    (0.02, 0.2, 20),
    (1.0, 0.95, 40),
    (5.0, 0.7, 1),
    (0.3, 0.6, 96),
    (0.05, 0.35, 5),
]


def sequences(ref, rng):
    """(label, u) pairs within [-u_max, u_max] for one quantizer."""
    u_min, top = ref.u_min, ref.u_max
    lo = 0.05 * u_min
    n = SEQ_LEN
    out = []

    def loguni(size):
        return np.exp(rng.uniform(np.log(lo), np.log(top), size))

    out.append(("uniform", rng.uniform(-top, top, n)))
    out.append(("log-uniform", loguni(n) * rng.choice([-1.0, 1.0], n)))
    # multiplicative random walk with sign flips
    v, walk = 3.0 * u_min, []
    for _ in range(n):
        r = rng.random()
        if r < 0.03:
            v = -v
        elif r < 0.93:
            v *= math.exp(rng.uniform(-0.25, 0.25))
        if not lo <= abs(v) <= top:
            v = math.copysign(3.0 * u_min, v)
        walk.append(v)
    out.append(("random-walk", np.array(walk)))
    # additive random walk about the dead zone, with holds
    w = np.cumsum(rng.normal(0.0, 0.3 * u_min, n))
    w = np.repeat(w[: n // 2], 2)
    out.append(("walk-dead-zone", np.clip(w, -top, top)))
    p = np.linspace(0.0, 4.0, n, endpoint=False)
    out.append(("sweep", top * np.where(p < 1, p, np.where(p < 3, 2 - p, p - 4))))
    # geometric sweep up and down through every level
    g = np.exp(np.linspace(np.log(lo), np.log(top), n // 2))
    out.append(("geometric-sweep", np.concatenate([g, g[::-1]])))
    # oscillations about random centres, small and large amplitude
    t = np.arange(n)
    ctr = loguni(4)
    amp = np.array([0.02, 0.1, 0.3, 0.6])
    osc = np.concatenate([ctr[j] * (1 + amp[j] * np.sin(0.9 * t[: n // 4])) for j in range(4)])
    out.append(("oscillation", np.clip(osc, -top, top)))
    # threshold probes: each threshold, just below, just above, approached both ways
    d = ref.delta
    ks = sorted(set(rng.integers(1, ref.K + 1, 6).tolist()) | {1, ref.K})
    th = [u_min / (1 + d)]
    for k in ks:
        uk = ref.level(k)
        th += [uk, uk / (1 - d)]
        if k > 1:
            th.append(ref.level(k - 1) / (1 - d))
    probe = []
    for x in th:
        for f in (1 - 1e-9, 1.0, 1 + 1e-9, 1.0, 1 - 1e-9, 0.5, 1.0, 2.0, 1.0):
            probe.append(min(x * f, top))
    probe = np.array(probe)
    out.append(("thresholds", probe))
    out.append(("thresholds-negative", -probe))
    out.append(("top", np.array([top, 0.5 * top, top, -top, -0.999 * top, top, 0.0, -top])))
    return [(lbl, np.clip(np.asarray(u, np.float64), -top, top)) for lbl, u in out]


def quant_cases(ref_mod, rng):
    cases = []
    for kind in KINDS:
        for reading in READINGS:
            if kind != "hysteresis" and reading != "relay":
                continue
            for u_min, rho, levels in QUANT_CONFIGS:
                probe = ref_mod.QuantizerRef("log", u_min, rho, n_levels=levels)
                for label, u in sequences(probe, rng):
                    if kind == "none":
                        u = u * 10.0 ** rng.uniform(-3, 3)  # pass-through: any size
                    q = ref_mod.QuantizerRef(kind, u_min, rho, n_levels=levels, reading=reading)
                    out = np.asarray(q.run(u), np.float64)
                    assert out.shape == u.shape
                    cases.append((kind, reading, u_min, rho, levels, label, u, out))
    return cases


# ----------------------------------------------------------------- writer
def write_header(path: pathlib.Path, seed: int, source: str, fz, qz) -> None:
    lines = [
        f"/* golden_vectors.h - generated by c_core/tests/gen_golden.py --seed {seed}",
        f" * from {source}. A build product: do not edit or commit. */",
        "#ifndef PYFC_GOLDEN_VECTORS_H",
        "#define PYFC_GOLDEN_VECTORS_H",
        f"#define GOLDEN_MAX_N {MAX_N}",
        f"#define GOLDEN_MAX_M {MAX_M}",
        "typedef struct {",
        "    int n, m;",
        "    double x[GOLDEN_MAX_N];",
        "    double centres[GOLDEN_MAX_M * GOLDEN_MAX_N], sigmas[GOLDEN_MAX_M * GOLDEN_MAX_N];",
        "    double phi[GOLDEN_MAX_M], jac[GOLDEN_MAX_M * GOLDEN_MAX_N];",
        "} golden_fuzzy_case;",
        "typedef struct {",
        "    int kind, reading; /* fc_quant_kind, fc_hyst_reading */",
        "    double u_min, rho;",
        "    int n_levels;",
        "    int offset, length; /* into golden_quant_u / golden_quant_q */",
        "    const char *label;",
        "} golden_quant_case;",
        f"#define GOLDEN_N_FUZZY {len(fz)}",
        "static const golden_fuzzy_case golden_fuzzy[GOLDEN_N_FUZZY] = {",
    ]
    mn = MAX_M * MAX_N
    for n, m, x, c, s, phi, jac in fz:
        lines.append(
            f"    {{{n}, {m}, {arr(x, MAX_N)},\n     {arr(c, mn)},\n     {arr(s, mn)},\n"
            f"     {arr(phi, MAX_M)},\n     {arr(jac, mn)}}},"
        )
    lines.append("};")
    us, qs, rows, off = [], [], [], 0
    for kind, reading, u_min, rho, levels, label, u, out in qz:
        rows.append(
            f"    {{{KINDS[kind]}, {READINGS[reading]}, {lit(u_min)}, {lit(rho)}, {levels}, "
            f'{off}, {len(u)}, "{kind}/{reading} {label}"}},'
        )
        us.extend(u)
        qs.extend(out)
        off += len(u)
    lines += [f"#define GOLDEN_N_QUANT {len(rows)}", f"#define GOLDEN_N_SAMPLES {off}"]
    lines.append("static const golden_quant_case golden_quant[GOLDEN_N_QUANT] = {")
    lines += rows
    lines.append("};")
    for name, vals in (("golden_quant_u", us), ("golden_quant_q", qs)):
        lines.append(f"static const double {name}[GOLDEN_N_SAMPLES] = {{")
        for i in range(0, len(vals), 6):
            lines.append("    " + ", ".join(lit(v) for v in vals[i : i + 6]) + ",")
        lines.append("};")
    lines.append("#endif /* PYFC_GOLDEN_VECTORS_H */")
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text("\n".join(lines) + "\n")
    tmp.replace(path)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out", type=pathlib.Path, help="header to write (in the build dir)")
    ap.add_argument("--seed", type=int, default=20240601)
    args = ap.parse_args(argv)
    ref, source = load_reference()
    rng = np.random.default_rng(args.seed)
    fz = fuzzy_cases(ref, rng)
    qz = quant_cases(ref, rng)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    write_header(args.out, args.seed, "pyfc.reference", fz, qz)
    n_samples = sum(len(c[6]) for c in qz)
    print(f"gen_golden: {len(fz)} fuzzy cases, {len(qz)} quantizer sequences "
          f"({n_samples} samples) from {source} -> {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
