#!/usr/bin/env bash
# The edge's Debian package: builds it with cargo-deb (pinned) into out/deb/, installs it with
# dpkg, checks what it installed (the installed binary, its config, the systemd unit, the udev
# rules, the service's user), then purges it, leaving the machine as it was. On a fresh Debian
# 12 machine after scripts/bootstrap.sh (and test.sh) the release build is already there.
#   bash scripts/package.sh               build, install, check, purge
#   bash scripts/package.sh --build-only  build the .deb only (on a board that has it installed)
set -euo pipefail
cd "$(dirname "$0")/.."

CARGO_DEB_VERSION=3.8.0
build_only=false
case "${1:-}" in
    "") ;;
    --build-only) build_only=true ;;
    *) echo "usage: $0 [--build-only]" >&2; exit 2 ;;
esac
begun=$(date +%s)
SUDO=""
[ "$(id -u)" -eq 0 ] || SUDO=sudo
source scripts/apt_install_missing.sh
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$HOME/.cache/sonotrack-target}"

# dpkg's state of the package: installed, config-files (removed, its conffile kept), ...
package_state() { dpkg-query -W -f='${db:Status-Status}' sonotrack-edge 2>/dev/null || true; }
state=$(package_state)
if ! $build_only && [ -n "$state" ] && [ "$state" != not-installed ]; then
    echo "sonotrack-edge is on this machine ($state): the install check would purge it, with its" >&2
    echo "/etc/sonotrack/edge.toml. Remove it first (dpkg --purge sonotrack-edge) or use --build-only." >&2
    exit 1
fi

# dpkg-shlibdeps (dpkg-dev) computes the package's Depends; udevadm (udev) checks the rules.
packages=(dpkg-dev)
$build_only || packages+=(udev)
apt_install_missing "${packages[@]}"
if [ "$(cargo deb --version 2>/dev/null)" != "cargo-deb $CARGO_DEB_VERSION" ]; then
    # Its own build folder, not the project's target dir.
    env -u CARGO_TARGET_DIR cargo install cargo-deb --version "$CARGO_DEB_VERSION" --locked
fi

# The same build as bootstrap.sh's, so after it there is nothing to do. (-p sonotrack-edge alone
# would resolve other features for shared crates and rebuild a good part of the edge.)
cargo build --release --workspace
mkdir -p out/deb
rm -f out/deb/sonotrack-edge_*.deb
packing=$(date +%s)
deb=$(cargo deb -p sonotrack-edge --no-build --output out/deb/ | tail -n 1)
packed=$(date +%s)
[ -f "$deb" ] || { echo "cargo deb wrote no package (said: $deb)" >&2; exit 1; }
version=$(dpkg-deb -f "$deb" Version)
arch=$(dpkg-deb -f "$deb" Architecture)
size_mib=$(awk -v b="$(stat -c %s "$deb")" 'BEGIN { printf "%.1f", b / 1048576 }')
installed_mib=$(awk -v k="$(dpkg-deb -f "$deb" Installed-Size)" 'BEGIN { printf "%.1f", k / 1024 }')
echo "Depends: $(dpkg-deb -f "$deb" Depends)"
if $build_only; then
    echo "package: sonotrack-edge $version $arch, $size_mib MiB (installed $installed_mib MiB): $deb; cargo deb $(( packed - packing )) s"
    exit 0
fi

# Whatever happens from here, the machine is left as it was: the package purged, and the
# sonotrack user removed when this run created it (the package itself keeps it on purge).
user_existed=false
getent passwd sonotrack >/dev/null && user_existed=true
selftest=/run/udev/rules.d/99-sonotrack-selftest.rules
cleanup() {
    $SUDO rm -f "$selftest"
    local state
    state=$(package_state)
    if [ -n "$state" ] && [ "$state" != not-installed ]; then
        $SUDO dpkg --purge sonotrack-edge >/dev/null
    fi
    if ! $user_existed && getent passwd sonotrack >/dev/null; then
        # (Without cron, deluser warns that it skips the user's crontab: there is none.)
        $SUDO deluser --system --quiet sonotrack >/dev/null 2>&1 || true
        if getent group sonotrack >/dev/null; then $SUDO delgroup --system --quiet sonotrack >/dev/null 2>&1 || true; fi
        if getent passwd sonotrack >/dev/null; then echo "could not remove the user sonotrack" >&2; fi
    fi
}
trap cleanup EXIT
# A run stopped by a signal cleans up too (bash runs the EXIT trap on `exit`, not on a signal).
trap 'exit 130' INT TERM HUP
fail() { echo "package check failed: $*" >&2; exit 1; }

echo "installing $deb"
if ! $SUDO dpkg -i "$deb"; then
    # Missing runtime libraries: apt brings them and finishes the configuration.
    $SUDO apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -f -y -qq
fi
[ "$(package_state)" = installed ] || fail "not installed: $(package_state)"

# The installed binary, its libraries and its subcommands.
[ "$(command -v sonotrack-edge)" = /usr/bin/sonotrack-edge ] || fail "sonotrack-edge is not /usr/bin/sonotrack-edge on PATH"
if ldd /usr/bin/sonotrack-edge | grep "not found"; then fail "libraries missing"; fi
/usr/bin/sonotrack-edge --help >/dev/null || fail "sonotrack-edge --help"
sonotrack-edge run --help >/dev/null || fail "sonotrack-edge run --help"
echo "ok: /usr/bin/sonotrack-edge --help, run --help"

# The conffile, as shipped, read by the installed binary's own parser: `run` loads the config
# first, then the refinement, whose missing models stop it before any node starts.
dpkg-query -W -f='${Conffiles}\n' sonotrack-edge | grep -q "^ /etc/sonotrack/edge.toml " || fail "edge.toml is not a conffile"
cmp -s /etc/sonotrack/edge.toml packaging/edge/edge.toml || fail "/etc/sonotrack/edge.toml differs from packaging/edge/edge.toml"
out=$(timeout 20 /usr/bin/sonotrack-edge run --config /etc/sonotrack/edge.toml --refine /nonexistent/sonotrack-models 2>&1 || true)
case "$out" in
    *"the refinement"*) ;;
    *) fail "the installed edge.toml did not parse (or run went further than expected): $out" ;;
esac
echo "ok: /etc/sonotrack/edge.toml is a conffile and parses"
for f in us_encoder us_frame refine_window; do
    for p in f32 int8; do
        [ -s "/usr/share/sonotrack-edge/models/$f.$p.onnx" ] || fail "model $f.$p.onnx missing"
    done
done

# The service's user.
groups=$(id -nG sonotrack 2>/dev/null) || fail "the package made no user sonotrack"
member_of=" $groups "
for g in video dialout; do
    [[ "$member_of" == *" $g "* ]] || fail "sonotrack is not in group $g"
done
echo "ok: user $(id sonotrack)"

# The unit: systemd's own checks (they work on unit files without a running systemd). Any
# message is a failure: verify also names a missing binary, user or unknown key there.
unit=/usr/lib/systemd/system/sonotrack-edge.service
[ -f "$unit" ] || fail "$unit missing"
verify=$(systemd-analyze verify "$unit" 2>&1) || fail "systemd-analyze verify: $verify"
[ -z "$verify" ] || fail "systemd-analyze verify: $verify"
echo "ok: systemd-analyze verify $unit"
# A ceiling on the exposure score, so that a loosened sandbox shows (2.3 when written).
exposure=$(systemd-analyze security --offline=true --threshold=30 "$unit" 2>&1 | grep "Overall exposure") \
    || fail "systemd-analyze security: exposure above 3.0: $(systemd-analyze security --offline=true "$unit" 2>&1 | tail -n 1)"
echo "ok: systemd-analyze security: ${exposure#→ }"
# Installed, not enabled: the devices and the calibration come first.
state=$(systemctl is-enabled sonotrack-edge.service 2>&1 || true)
[ "$state" = disabled ] || fail "sonotrack-edge.service is '$state', expected disabled"

# The udev rules. Debian 12's udev (252) has no `udevadm verify` (254 and later): `udevadm test`
# parses every rules file and names each bad line as FILE:LINE, though it exits 0, so its output
# is read. A broken copy beside it proves the check can fail.
rules=/lib/udev/rules.d/99-sonotrack.rules
[ -f "$rules" ] || fail "$rules missing"
if udevadm verify --help >/dev/null 2>&1; then
    udevadm verify "$rules" || fail "udevadm verify $rules"
    echo "ok: udevadm verify $rules"
else
    $SUDO mkdir -p /run/udev/rules.d
    { cat "$rules"; echo 'SUBSYSTEM=="tty", SYMLNK+="sonotrack/broken"'; } | $SUDO tee "$selftest" >/dev/null
    test_out=$($SUDO udevadm test --action=add /sys/class/mem/null 2>&1) || fail "udevadm test: $test_out"
    $SUDO rm -f "$selftest"
    read_from=$(grep -o "Reading rules file: .*/99-sonotrack.rules$" <<<"$test_out" | sed 's/.*: //') \
        || fail "udevadm did not read 99-sonotrack.rules"
    if grep -F "99-sonotrack.rules:" <<<"$test_out"; then fail "udevadm test: errors in $read_from"; fi
    grep -qF "99-sonotrack-selftest.rules:" <<<"$test_out" || fail "udevadm test did not flag the broken copy"
    echo "ok: udevadm test parses $read_from without errors (and flags a broken copy)"
fi

# Removal: purge takes the binary, the unit, the rules and the conffile.
$SUDO dpkg --purge sonotrack-edge >/dev/null
for f in /usr/bin/sonotrack-edge "$unit" "$rules" /etc/sonotrack/edge.toml; do
    [ ! -e "$f" ] || fail "$f is still there after purge"
done
echo "ok: purged"
echo "package: sonotrack-edge $version $arch, $size_mib MiB (installed $installed_mib MiB): $deb; in $(( $(date +%s) - begun )) s (tools and build $(( packing - begun )) s, cargo deb $(( packed - packing )) s, install, checks and purge $(( $(date +%s) - packed )) s)"
