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

echo "setup: ok ($(cargo --version), $(python3 --version))"
