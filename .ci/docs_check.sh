#!/usr/bin/env bash
# docs_check.sh - the API reference (docs/api/) from the docstrings of the installed pyfc:
# a fresh venv installs pyfc with its docs extra (Sphinx) and builds the HTML with warnings as
# errors, so a broken docstring, a missing name or a bad cross-reference fails CI.
#
#   .ci/docs_check.sh WORKDIR      (from the repo root; WORKDIR gets the venv and WORKDIR/html)
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
W="${1:?usage: .ci/docs_check.sh WORKDIR}"
mkdir -p "$W"
python3 -m venv "$W/docs-venv"
"$W/docs-venv/bin/pip" install -q '.[docs]'
rm -rf "$W/html"
"$W/docs-venv/bin/sphinx-build" -W --keep-going -b html docs/api "$W/html"
test -s "$W/html/index.html"
grep -q 'pyfc.load_scenario' "$W/html/index.html"  # the API's entry points are documented
grep -q 'pyfc.Network' "$W/html/index.html"
echo "docs_check: API reference built in $W/html"
