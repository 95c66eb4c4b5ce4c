#!/usr/bin/env bash
# The README's second command: the whole test suite (unit, integration, the simulator's physics
# checks, and the session files through the reference Python readers in ../shared/tools).
set -euo pipefail
cd "$(dirname "$0")/.."
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$HOME/.cache/sonotrack-target}"
cargo test --release --workspace
