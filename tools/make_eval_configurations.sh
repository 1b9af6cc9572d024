#!/usr/bin/env bash
# Regenerates config/eval_configurations.toml, the versioned configurations of `igrasp eval`
# (Table III style): 70 seeded scenes of 8-10 catalog objects, each with a graspable target
# clear of its neighbours and an ambiguous query about it. igrasp's eval_cli test checks that
# the file is what the generator makes.
# Usage: tools/make_eval_configurations.sh [CONFIGS] [SEED]
set -euo pipefail
cd "$(dirname "$0")/.."
n=${1:-70}
seed=${2:-1}
cargo build --quiet -p igrasp --bin igrasp
target/debug/igrasp eval --write-configurations config/eval_configurations.toml --configs "$n" --seed "$seed"
echo "wrote config/eval_configurations.toml ($n configurations, seed $seed)"
