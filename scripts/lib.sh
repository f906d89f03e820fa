# Helpers shared by the scripts of this folder (sourced, not run).

# Runs its arguments as root: directly when root, else through sudo.
as_root() {
    if [ "$(id -u)" -eq 0 ]; then "$@"; else sudo "$@"; fi
}

# Installs those of the named Debian packages (name or name:arch) that are not
# installed; `apt-get update` first, and only when something is missing.
apt_install_missing() {
    local missing=() p
    for p in "$@"; do
        dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed' ||
            missing+=("$p")
    done
    if [ ${#missing[@]} -eq 0 ]; then return; fi
    echo "${0##*/}: installing ${missing[*]}"
    as_root apt-get update -qq >/dev/null ||
        echo "${0##*/}: apt-get update failed; installing from the current lists"
    as_root env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${missing[@]}" >/dev/null
}
