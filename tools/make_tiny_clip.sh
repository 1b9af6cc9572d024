#!/usr/bin/env bash
# Regenerates perception_proc/tests/fixtures/tiny_clip/ (committed; not needed to build or test)
# in a venv of its own: Hugging Face's CLIP tokenizer is the reference for ours.
set -euo pipefail
cd "$(dirname "$0")/.."
venv=.venv-tools
[ -x "$venv/bin/python" ] || python3 -m venv "$venv"
"$venv/bin/pip" install --quiet "transformers==4.57.1" "ftfy==6.3.1" "regex" "numpy>=2,<3" \
    "onnx==1.23.2" "onnxruntime==1.31.1"
"$venv/bin/python" tools/make_tiny_clip.py
