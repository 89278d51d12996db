#!/usr/bin/env bash
# wheel_check.sh - the wheel as a user without a compiler gets it:
#   1. python -m build: the sdist and one cp310-abi3 wheel (cffi's limited-API extensions),
#   2. auditwheel repair: a manylinux wheel,
#   3. a fresh venv installs it (binary packages only) and, with a PATH that holds no compiler
#      (CC=false too), runs the README's main job and a smoke test of both C cores.
#
#   .ci/wheel_check.sh WORKDIR      (from the repo root; WORKDIR gets the venvs and the wheels)
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
W="${1:?usage: .ci/wheel_check.sh WORKDIR}"
mkdir -p "$W"

python3 -m venv "$W/build-venv"
"$W/build-venv/bin/pip" install -q build auditwheel patchelf
"$W/build-venv/bin/python" -m build --outdir "$W/dist" . >"$W/build.log" 2>&1 || { tail -40 "$W/build.log"; exit 1; }
ls -l "$W/dist"
wheel=$(ls "$W"/dist/pyfc-*-cp310-abi3-*.whl)  # one abi3 wheel, or the check fails here
PATH="$W/build-venv/bin:$PATH" auditwheel repair "$wheel" -w "$W/wheelhouse"  # (patchelf from the venv)
fixed=$(ls "$W"/wheelhouse/pyfc-*-cp310-abi3-manylinux*.whl)
echo "repaired: $(basename "$fixed")"

python3 -m venv "$W/user-venv"
PIP_ONLY_BINARY=:all: "$W/user-venv/bin/pip" install -q "$fixed"
mkdir -p "$W/elsewhere" "$W/nocc"
ln -sf "$(command -v env)" "$W/nocc/env"
for cc in cc gcc clang; do
    if PATH="$W/user-venv/bin:$W/nocc" command -v "$cc" >/dev/null 2>&1; then
        echo "wheel_check: a compiler ($cc) is on the restricted PATH" >&2; exit 1
    fi
done
cd "$W/elsewhere"  # not the checkout: its pyfc/ would shadow the installed package
run() { env -i HOME="$W" PATH="$W/user-venv/bin:$W/nocc" CC=false "$@"; }
run pyfc --version
run pyfc run example1 | tail -n +1
run pyfc run example2 --real float32 --duration 20 --json >"$W/smoke.json"
run python -c '
import json, sys
import pyfc
from pyfc import scenario, sim
m = json.load(open(sys.argv[1]))
assert m["bounded"] and m["real"] == "float32", m
r = sim.simulate(scenario.load("example1"), duration=5.0)
assert r.metrics()["bounded"]
q = pyfc.Quantizer("hysteresis", u_min=0.02, rho=0.6, n_levels=20)
print("smoke: example2 in float32 bounded, example1 from Python bounded, a quantizer:", q)
' "$W/smoke.json"
