#!/usr/bin/env bash
# Builds a distribution wheel of the Python package (python/): abi3 for CPython ≥ 3.9,
# stripped, for glibc ≥ 2.28 (manylinux_2_28, linked against zig's glibc stubs: `pip install
# ziglang`), carrying the `shepherd` command (the package's console script). Prints the
# wheel's path, size and tags. A separate target folder, so the development build is kept.
#   scripts/build-wheel.sh [OUT_DIR]   (default: target/wheels-dist)
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-target/wheels-dist}
export CARGO_TARGET_DIR=${CARGO_TARGET_DIR:-target/dist}
python3 -c "import ziglang" 2>/dev/null || { echo "needs PyPI's ziglang: pip install ziglang" >&2; exit 2; }
# No debug info at all in the distribution (the development profile keeps line tables).
export CARGO_PROFILE_RELEASE_DEBUG=false
maturin build --release --strip --zig --compatibility manylinux_2_28 \
  -m python/Cargo.toml --out "$out"
wheel=$(ls -t "$out"/shepherding-*.whl | head -1)
echo "$wheel: $(du -h "$wheel" | cut -f1)"
python3 -m auditwheel show "$wheel" 2>/dev/null | head -5 || true
