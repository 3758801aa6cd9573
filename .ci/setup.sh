# Shared by .ci/run and .ci/reproduce (sourced from the repository's root): the interpreter
# (used directly, or a virtual environment when it is externally managed or lacks pip) and the
# Debian packages the caller lists in the array SYSTEM_PACKAGES, each installed only if
# missing. Afterwards `python` and `pip` are the ones to use. Needs say() and die().
#
# Environment:
#   PYTHON               interpreter to install into (default: python, else python3)
#   CROSSGEAR_VENV       virtual environment used when the interpreter is Debian's system
#                        Python (externally managed) or lacks pip (default ~/.cache/crossgear/venv)
export PIP_ROOT_USER_ACTION=ignore PIP_DISABLE_PIP_VERSION_CHECK=1

# ---- interpreter: use it directly, or a venv if it is externally managed or lacks pip ------
PYTHON=${PYTHON:-$(command -v python || command -v python3 || true)}
needs_venv() {
    [[ -z "$PYTHON" ]] && return 0
    "$PYTHON" -c 'import os, sys, sysconfig
sys.exit(not os.path.exists(os.path.join(sysconfig.get_path("stdlib"), "EXTERNALLY-MANAGED")))' \
        && return 0
    "$PYTHON" -m pip --version >/dev/null 2>&1 || return 0
    command -v python >/dev/null 2>&1 && command -v pip >/dev/null 2>&1 || return 0
    return 1
}
venv=0; needs_venv && venv=1

# ---- system packages (Debian): only what is missing ---------------------------------------
missing=()
if command -v dpkg >/dev/null 2>&1; then
    for package in "${SYSTEM_PACKAGES[@]}"; do
        dpkg -s "$package" >/dev/null 2>&1 || missing+=("$package")
    done
    if [[ -z "$PYTHON" ]]; then
        missing+=(python3 python3-venv)
    elif ((venv)) && ! "$PYTHON" -c 'import ensurepip' >/dev/null 2>&1; then
        missing+=(python3-venv)                                       # Debian splits venv off
    fi
    if ((${#missing[@]})); then
        sudo=""; [[ $EUID -eq 0 ]] || sudo="sudo"
        say "installing ${missing[*]}"
        $sudo apt-get update
        DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y "${missing[@]}"
    fi
else
    say "no dpkg: not a Debian system, installing no system packages"
fi
PYTHON=${PYTHON:-$(command -v python3 || true)}
[[ -n "$PYTHON" ]] || die "no python found"
"$PYTHON" -c 'import sys; sys.exit(sys.version_info < (3, 11))' \
    || die "$PYTHON is $("$PYTHON" -V 2>&1); Python >= 3.11 is required"
if ((venv)); then
    VENV=${CROSSGEAR_VENV:-${XDG_CACHE_HOME:-$HOME/.cache}/crossgear/venv}
    [[ -x "$VENV/bin/python" ]] || { say "creating $VENV"; "$PYTHON" -m venv "$VENV"; }
    # shellcheck disable=SC1091
    source "$VENV/bin/activate"
fi
say "python: $(command -v python) ($(python -V 2>&1))"

