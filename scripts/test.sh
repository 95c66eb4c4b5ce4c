#!/usr/bin/env bash
# The README's second command: the whole test suite (unit, integration, the simulator's physics
# checks, and the session files through the reference Python readers in ../shared/tools).
set -euo pipefail
cd "$(dirname "$0")/.."
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$HOME/.cache/sonotrack-target}"
# The no_std core must keep building for firmware that shares it.
cargo build --release -q -p sonotrack-shared --no-default-features
log=$(mktemp)
trap 'rm -f "$log"' EXIT
cargo test --release --workspace 2>&1 | tee "$log"
# One closing line over every test binary (cargo prints one per binary, doc-tests last).
awk '/^test result:/ { p += $4; f += $6 } END { printf "tests: %d passed, %d failed\n", p, f }' "$log"
