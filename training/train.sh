#!/usr/bin/env bash
# Reproduces the shipped models in models/ from nothing: builds the simulator and the edge,
# simulates the training set (training/sets/train.toml, seeds disjoint from every benchmark
# set), writes its windows with the edge's own input code, trains the three networks, exports
# f32 and int8 ONNX with the test vectors, and checks them with onnxruntime.
#   bash training/train.sh            # PYTHON=/path/to/python to use another interpreter
set -euo pipefail
cd "$(dirname "$0")/.."
PYTHON="${PYTHON:-python3}"
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$HOME/.cache/sonotrack-target}"
# Always reinstall the package: an older copy in site-packages would train the old networks.
"$PYTHON" -m pip install -q ./training 2>/dev/null || "$PYTHON" -m pip install -q --break-system-packages ./training
cargo build --release -p sonotrack-edge -p sonotrack-hil-tests
bin="$CARGO_TARGET_DIR/release"
"$bin/sonotrack-sim" generate-set --set training/sets/train.toml
rm -rf bench_out/train_data
"$bin/sonotrack-edge" refine-dataset bench_out/train/*.mcap --out bench_out/train_data
"$PYTHON" -m sonotrack_training.train --data bench_out/train_data --out models "$@"
