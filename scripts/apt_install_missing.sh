# Sourced by bootstrap.sh and package.sh: `apt_install_missing PACKAGE...` installs, with one
# apt-get call, those of the Debian packages that are not installed yet (sudo where not root).
apt_install_missing() {
    local sudo="" p missing=()
    [ "$(id -u)" -eq 0 ] || sudo=sudo
    for p in "$@"; do
        dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
    done
    if [ ${#missing[@]} -gt 0 ]; then
        echo "installing: ${missing[*]}"
        $sudo apt-get update -qq
        DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq "${missing[@]}"
    fi
}
