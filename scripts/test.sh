#!/usr/bin/env bash
# The README's second command: the whole test suite (unit, integration, the simulator's physics
# checks, and the session files through the reference Python readers, which
# hil_tests/tools/check_session.py drives; fixtures come from testdata/).
set -euo pipefail
cd "$(dirname "$0")/.."
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$HOME/.cache/sonotrack-target}"
# The no_std core must keep building for firmware that shares it.
cargo build --release -q -p sonotrack-shared --no-default-features
log=$(mktemp)
trap 'rm -f "$log"' EXIT
# Every test binary runs even when one fails, so one failure does not hide the others.
status=0
cargo test --release --workspace --no-fail-fast 2>&1 | tee "$log" || status=$?
# One closing line over every test binary (cargo prints one per binary, doc-tests last); a test
# its watchdog ended (hil_tests/src/watchdog.rs) ends its binary before that line, so it counts here.
awk '/^test result:/ { p += $4; f += $6 } /^watchdog: test / { f += 1 } END { printf "tests: %d passed, %d failed\n", p, f }' "$log"
if [ "$status" -ne 0 ]; then
    echo "failed test binaries (rerun each with cargo test --release ...):"
    grep -E '^\s+`-p [^`]+`|error: test failed, to rerun pass' "$log" | sed 's/^/  /' || true
fi
exit "$status"
