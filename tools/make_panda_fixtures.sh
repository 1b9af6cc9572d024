#!/usr/bin/env bash
# Regenerates robot_model/tests/fixtures/panda_pinocchio.json with Pinocchio from PyPI, in a venv
# of its own (not needed to build or test: the fixture is committed).
set -euo pipefail
cd "$(dirname "$0")/.."
venv=.venv-tools
[ -x "$venv/bin/python" ] || python3 -m venv "$venv"
"$venv/bin/pip" install --quiet "pin==4.1.0"
"$venv/bin/python" tools/make_panda_fixtures.py
sha256sum robot_model/tests/fixtures/panda_pinocchio.json
