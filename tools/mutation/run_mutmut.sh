#!/usr/bin/env bash
# Mutation testing of pyfc's Python modules with mutmut (docs/mutation.md), in a scratch
# copy of the checkout so that nothing here changes. Needs the project installed with the
# extra (pip install '.[test,mutation]'): mutmut imports pyfc from its copy, which gets the
# compiled C core (pyfc/_core*.so) of the installed package, built from the same c_core.
#
#   tools/mutation/run_mutmut.sh [OUT_DIR] [MUTANT_NAME_GLOBS...]
#
# Config: [tool.mutmut] in pyproject.toml. OUT_DIR (default /tmp/pyfc-mutmut) keeps the
# copy and mutmut's results; globs (e.g. 'pyfc.record.x_Recorder__summary*') bound the run.
set -euo pipefail
repo=$(cd "$(dirname "$0")/../.." && pwd)
py=${PYTHON:-python3}
out=${1:-/tmp/pyfc-mutmut}
shift || true
rm -rf "$out" && mkdir -p "$out"
(cd "$repo" && git ls-files -z | xargs -0 cp --parents -t "$out")
(cd / && "$py" - "$out/pyfc") <<'PY'
import importlib, shutil, sys
for name in ("pyfc._core", "pyfc._core_f32"):
    shutil.copy2(importlib.import_module(name).__file__, sys.argv[1])
PY
cd "$out"
"$py" -m mutmut run --max-children "${MUTMUT_CHILDREN:-2}" "$@" || true
"$py" -m mutmut results --all true > results-all.txt || true
"$py" -m mutmut export-cicd-stats || true
grep -Ec ': killed$' results-all.txt | sed 's/^/killed: /' || true
grep -Ev ': killed$' results-all.txt || true
