#!/usr/bin/env bash
# The README's first command: on a fresh Debian 12 machine that has only the Rust toolchain,
# installs what is missing (Debian packages, the Python session readers the tests use), builds
# the workspace and runs the main job: simulate a 30 s session and write its preview under out/.
set -euo pipefail
cd "$(dirname "$0")/.."

source scripts/apt_install_missing.sh
# libclang and clang: the opencv crate generates its bindings with them at build time.
# chromium and its chromedriver: the bedside view's tests run the page in a real headless browser.
packages=(pkg-config clang libclang-dev libopencv-dev libfontconfig1-dev libfreetype6-dev fonts-dejavu-core python3 python3-pip chromium chromium-driver)
apt_install_missing "${packages[@]}"
# The reference readers the tests check our files and streams with: MCAP, pyigtl (with crcmod
# and numpy) as a real OpenIGTLink client, SimpleITK and pynrrd for volumes, onnxruntime for the models and onnx for the exact int8 reference,
# Selenium to drive chromium. Pinned, so that every machine checks against the same readers.
python_packages=(mcap==1.6.0 mcap-ros2-support==0.6.0 pyigtl==0.3.4 crcmod==1.7 numpy==2.4.6 SimpleITK==2.5.8 pynrrd==1.1.3 onnxruntime==1.32.0 onnx==1.23.2 selenium==4.27.1)
have_pinned() {
    python3 - "$@" <<'PY'
import sys
from importlib.metadata import version, PackageNotFoundError
try:
    sys.exit(0 if all(version(n) == v for n, v in (a.split("==") for a in sys.argv[1:])) else 1)
except PackageNotFoundError:
    sys.exit(1)
PY
}
if ! have_pinned "${python_packages[@]}"; then
    python3 -m pip install -q "${python_packages[@]}" 2>/dev/null \
        || python3 -m pip install -q --break-system-packages "${python_packages[@]}"
fi

export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$HOME/.cache/sonotrack-target}"
cargo build --release --workspace
bin="$CARGO_TARGET_DIR/release"
"$bin/sonotrack-sim" --pattern s --seed 3 --duration-s 30 --out out/session.mcap --preview out/preview
"$bin/sonotrack-edge" inspect out/session.mcap
"$bin/sonotrack-host" trajectory-metrics out/session.mcap --reference /gt/probe_pose --estimate /tracker/probe_pose
