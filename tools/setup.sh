#!/usr/bin/env bash
# Installs what igrasp's build, demo and tests need. Idempotent: safe to run again at any time.
# Needs only the Rust toolchain and Python 3 with pip on the machine; everything else comes from
# the package registries through this script.
set -euo pipefail
cd "$(dirname "$0")/.."

need() {
    command -v "$1" >/dev/null 2>&1 || { echo "setup: '$1' not found: $2" >&2; exit 1; }
}
need cargo "install the Rust toolchain (rustup, stable 1.95 or newer)"
need python3 "install Python 3 with pip"

# iceoryx2 keeps shared memory in /dev/shm and node state under /tmp/iceoryx2.
if [ ! -d /dev/shm ] || [ ! -w /dev/shm ]; then
    echo "setup: /dev/shm is missing or not writable; iceoryx2 needs it" >&2
    exit 1
fi

# Every crate, at the versions of Cargo.lock, so the build itself needs no network.
cargo fetch --locked --quiet

# ONNX Runtime 1.31 (the API version of the `ort` crate we build against), from the Python
# package index into .deps/python; perception finds .deps/onnxruntime/libonnxruntime.so without
# any variable set. numpy and onnx are for the model scripts in tools/.
ort_version=1.31.1
deps=.deps
if ! [ -f "$deps/python/onnxruntime-$ort_version.dist-info/METADATA" ]; then
    python3 -m pip install --quiet --disable-pip-version-check --no-warn-script-location \
        --target "$deps/python" --upgrade "onnxruntime==$ort_version" "numpy>=2,<3" "onnx==1.23.2"
fi
lib=$(ls "$deps"/python/onnxruntime/capi/libonnxruntime.so.* 2>/dev/null | head -n 1 || true)
if [ -z "$lib" ]; then
    echo "setup: onnxruntime==$ort_version installed no libonnxruntime.so under $deps/python" >&2
    exit 1
fi
mkdir -p "$deps/onnxruntime"
ln -sfn "../python/onnxruntime/capi/$(basename "$lib")" "$deps/onnxruntime/libonnxruntime.so"

echo "setup: ok ($(cargo --version), $(python3 --version), onnxruntime $ort_version)"
