#!/usr/bin/env bash
# Retrains the synthetic grounding backend and rewrites models/synthetic/ (committed; not needed
# to build or test). Seeded end to end: the same catalog gives the same models.
#   tools/make_grounding_models.sh [scenes] [first seed]
# Training scenes are seeded from 2^40 up; perception-eval and the tests only use seeds below.
set -euo pipefail
cd "$(dirname "$0")/.."
scenes=${1:-2000}
first=${2:-1099511627776}
tools/setup.sh
data=target/grounding_dataset
cargo run --quiet --release -p perception_proc --example make_dataset -- "$data" "$scenes" "$first"
PYTHONPATH=.deps/python python3 tools/train_grounding_models.py "$data" --out models/synthetic
