#!/usr/bin/env bash
# Builds the distribution wheel of the Python package (python/): abi3 for CPython >= 3.9,
# stripped, for glibc >= 2.17 (manylinux2014), carrying the `shepherd` command (the package's
# console script). Prints the wheel's path, size and tag.
#   scripts/build-wheel.sh [OUT_DIR]   (default: target/wheels-dist)
#   SHEPHERD_WHEEL_GLIBC=2.28 scripts/build-wheel.sh   (another glibc floor)
#
# It reuses the release build (`cargo build --release`, the tests' build): only the module's
# own crate is compiled again, and linked by zig (PyPI's `ziglang`, through `maturin zig cc`)
# against the glibc stubs of the floor instead of this machine's glibc. Nothing else needs
# zig: Rust objects do not name glibc versions, and the C the dependencies compile asks for
# nothing newer (maturin's audit checks every versioned symbol before it tags the wheel).
# A minute or two after the release build; about 15 from nothing.
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-target/wheels-dist}
glibc=${SHEPHERD_WHEEL_GLIBC:-2.17}
python3 -c "import ziglang" 2>/dev/null || { echo "build-wheel: needs PyPI's ziglang: pip install ziglang" >&2; exit 2; }
maturin=$(command -v maturin) || { echo "build-wheel: needs maturin: pip install maturin==1.16.0" >&2; exit 2; }
arch=$(uname -m)
case $glibc in
    2.17) tag=manylinux2014 ;;
    2.*) tag=manylinux_${glibc/./_} ;;
    *) echo "build-wheel: SHEPHERD_WHEEL_GLIBC=$glibc: give a glibc version such as 2.17 or 2.28" >&2; exit 2 ;;
esac
# The linker, one file per floor (cargo links again when the linker's path changes, not
# when a file's content does).
linker=$PWD/target/wheel-linker/cc-$arch-linux-gnu.$glibc
mkdir -p "$(dirname "$linker")"
printf '#!/bin/sh\nexec "%s" zig cc -- -g -fno-sanitize=all -target %s-linux-gnu.%s "$@"\n' \
    "$maturin" "$arch" "$glibc" >"$linker.tmp"
chmod +x "$linker.tmp"
mv "$linker.tmp" "$linker"
mkdir -p "$out"
"$maturin" build --release --strip --compatibility "$tag" -m python/Cargo.toml --out "$out" \
    -- -C "linker=$linker"
wheel=$(ls -t "$out"/shepherding-*"$tag"*.whl | head -1)
echo "$wheel: $(du -h "$wheel" | cut -f1)"
