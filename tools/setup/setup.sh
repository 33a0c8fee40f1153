#!/usr/bin/env bash
# One idempotent setup step for a fresh Debian 12 machine: the apt packages for
# the build and the tools, a Python virtual environment (.venv) with the lcm
# module, numpy, matplotlib and pytest, the tools package (tools/pyproject.toml,
# editable), and Java for lcm-spy. When everything is already there it finishes
# in about a second.
#
# LCM: Debian 12's 1.3.1 everywhere. C++ links Debian's liblcm, lcm-gen,
# lcm-logger and lcm-spy are Debian's, and the Python module is built from the
# same 1.3.1 source (Debian's source archive) with a small patch for Python
# 3.11's C API (tools/setup/lcm-python-1.3.1-py3.11.patch). README says why.
set -euo pipefail

ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
VENV=${HEXAPOD_VENV:-$ROOT/.venv}
CACHE=${HEXAPOD_CACHE:-$ROOT/.cache}
PYTHON=${HEXAPOD_PYTHON:-python3}

APT_PACKAGES=(
  build-essential cmake ninja-build pkg-config git
  libeigen3-dev libode-dev libsundials-dev libyaml-cpp-dev
  libgtest-dev libbenchmark-dev
  liblcm-dev liblcm-bin liblcm-java libjchart2d-java libglib2.0-dev
  default-jdk-headless
  python3 python3-dev python3-venv
  iproute2 procps xvfb xauth x11-utils rt-tests valgrind ffmpeg
  clang libclang-rt-14-dev libomp-14-dev
  libcli11-dev imagemagick x11-apps
)
# mcap, foxglove-sdk, jsonschema, websockets: the Foxglove export and bridge and their tests;
# yourdfpy, mujoco: the URDF's test and the benchmark against MuJoCo (issues 17, 18);
# pybind11: the rollout's Python module, built by CMake; cma, ray: tools/hexapod learn (issue 16).
PY_PACKAGES=(numpy matplotlib pytest pyyaml pillow setuptools wheel tqdm pybind11
             mcap foxglove-sdk jsonschema websockets yourdfpy mujoco cma ray)

say() { printf 'setup: %s\n' "$*"; }
die() { printf 'setup: error: %s\n' "$*" >&2; exit 1; }

# --- apt -------------------------------------------------------------------
missing=()
for pkg in "${APT_PACKAGES[@]}"; do
  status=$(dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null || true)
  [[ "$status" == "install ok installed" ]] || missing+=("$pkg")
done
if ((${#missing[@]})); then
  if [[ $(id -u) -ne 0 ]] && ! command -v sudo >/dev/null; then
    die "missing Debian packages: ${missing[*]}
  install them as root with:  apt-get update && apt-get install -y ${missing[*]}"
  fi
  SUDO=(); [[ $(id -u) -eq 0 ]] || SUDO=(sudo)
  say "installing ${#missing[@]} Debian packages: ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  "${SUDO[@]}" apt-get update -qq || die "apt-get update failed: is a Debian mirror reachable?"
  "${SUDO[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null ||
    die "apt-get install failed for: ${missing[*]}"
fi

# --- Python virtual environment ------------------------------------------------
if [[ ! -x "$VENV/bin/python" ]]; then
  say "creating the Python virtual environment in $VENV"
  "$PYTHON" -m venv "$VENV" || die "python3 -m venv failed: install python3-venv"
fi
PIP=("$VENV/bin/python" -m pip --disable-pip-version-check -q)
if ! "$VENV/bin/python" -c "import numpy, matplotlib, pytest, yaml, PIL, setuptools, wheel, tqdm, pybind11, mcap, foxglove, jsonschema, websockets, yourdfpy, mujoco, cma, ray" 2>/dev/null; then
  say "installing Python packages: ${PY_PACKAGES[*]}"
  "${PIP[@]}" install "${PY_PACKAGES[@]}" || die "pip install failed for ${PY_PACKAGES[*]}: is PyPI reachable?"
fi

# --- the lcm Python module, LCM 1.3.1 like the rest ----------------------------
if ! "$VENV/bin/python" -c "import lcm, sys; sys.exit(0 if hasattr(lcm, 'EventLog') else 1)" 2>/dev/null; then
  tarball=$CACHE/lcm_1.3.1+repack1.orig.tar.gz
  mkdir -p "$CACHE"
  if [[ ! -s "$tarball" ]]; then
    say "fetching the LCM 1.3.1 source from Debian's source archive"
    lists=$CACHE/apt-src-lists
    mkdir -p "$lists/partial"
    cat >"$CACHE/deb-src.sources" <<EOF
Types: deb-src
URIs: http://deb.debian.org/debian
Suites: bookworm
Components: main
Signed-By: /usr/share/keyrings/debian-archive-keyring.gpg
EOF
    apt_src=(-o Dir::Etc::SourceList="$CACHE/deb-src.sources" -o Dir::Etc::SourceParts=/dev/null
             -o Dir::State::Lists="$lists" -o Debug::NoDropPrivs=1 -o APT::Sandbox::User=root)
    apt-get "${apt_src[@]}" update -qq >/dev/null 2>&1 || true
    # Only the upstream tarball is needed; the Debian patch set is not.
    (cd "$CACHE" && apt-get "${apt_src[@]}" source --download-only -qq lcm >/dev/null 2>&1 || true)
    [[ -s "$tarball" ]] || die "could not fetch the LCM 1.3.1 source (lcm_1.3.1+repack1.orig.tar.gz)
  from Debian's source archive. Put that file in $CACHE by hand, then run setup again."
  fi
  say "building the lcm Python module (1.3.1) into $VENV"
  work=$(mktemp -d)
  tar xzf "$tarball" -C "$work"
  (cd "$work/lcm-1.3.1" && patch -s -p1 <"$ROOT/tools/setup/lcm-python-1.3.1-py3.11.patch")
  (cd "$work/lcm-1.3.1/lcm-python" && "${PIP[@]}" install --no-build-isolation . >/dev/null) ||
    die "building the lcm Python module failed (needs python3-dev and libglib2.0-dev)"
  rm -rf "$work"
  "$VENV/bin/python" -c "import lcm; lcm.LCM('memq://')" || die "the lcm Python module does not load"
fi

# --- the tools package (tools/pyproject.toml) ---------------------------------
# Installed editable, so that `python -m hexapod_tools` runs this checkout's
# sources from any directory and pip checks the dependencies' lower bounds. A
# venv shared by several checkouts (HEXAPOD_VENV) runs the tools of the one
# that ran setup last: setup from another checkout re-points it. The stamp
# (checkout and pyproject.toml's hash) keeps a second run to one import check.
site=$("$VENV/bin/python" -c "import sysconfig; print(sysconfig.get_paths()['purelib'])")
want="$ROOT/tools"
stamp="$VENV/hexapod-tools.installed"
record="$want $(sha256sum "$want/pyproject.toml" | cut -d' ' -f1)"
installed_here() {
  [[ "$(cat "$stamp" 2>/dev/null)" == "$record" ]] &&
    (cd / && "$VENV/bin/python" -c 'import os, sys, hexapod_tools as t
sys.exit(os.path.realpath(os.path.dirname(t.__file__)) != os.path.realpath(sys.argv[1]))' "$want/hexapod_tools") 2>/dev/null
}
if ! installed_here; then
  say "installing the tools package (editable) from $want"
  "${PIP[@]}" install --no-build-isolation -e "$want[test,bench,learn]" >/dev/null ||
    die "pip install -e $want failed (see the lower bounds in $want/pyproject.toml)"
  rm -f "$site/hexapod.pth"  # how the tools were found before they were a package
  printf '%s\n' "$record" >"$stamp"
  installed_here || die "the tools package does not import from $want after its install"
fi

say "ready (LCM $(pkg-config --modversion lcm), $("$VENV/bin/python" --version), $(java -version 2>&1 | head -n1))"
