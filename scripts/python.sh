#!/usr/bin/env bash
# The Python package: `scripts/python.sh install` makes the project's virtualenv (.venv) and
# installs the package into it (built by maturin from crates/python, with what the studies
# and tests use); `scripts/python.sh test` also runs its tests (pytest, against the CLI the
# cargo build made). Set MANNEQUIN_PY_RELEASE=1 for an optimised build (slower to build).
set -euo pipefail
cd "$(dirname "$0")/.."

what="${1:-install}"
venv=".venv"
if ! python3 -m venv --help >/dev/null 2>&1 || ! python3 -c 'import ensurepip' >/dev/null 2>&1; then
  if [ "$(id -u)" -eq 0 ] && command -v apt-get >/dev/null 2>&1; then
    echo "== installing python3-venv"
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq python3-venv python3-pip
  else
    echo "error: please install python3-venv" >&2
    exit 1
  fi
fi
if [ ! -x "$venv/bin/python" ]; then
  echo "== making the virtualenv $venv"
  python3 -m venv "$venv"
fi
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check -r crates/python/requirements-test.txt
profile=()
[ "${MANNEQUIN_PY_RELEASE:-0}" = 1 ] && profile=(--release)
echo "== building the package into $venv (maturin develop ${profile[*]})"
(cd crates/python && VIRTUAL_ENV="$PWD/../../$venv" PATH="$PWD/../../$venv/bin:$PATH" \
  maturin develop --locked --quiet "${profile[@]}")
case "$what" in
  install) ;;
  test)
    echo "== the Python tests (pytest)"
    bin="${CARGO_TARGET_DIR:-target}/debug/mannequin"
    [ -x "$bin" ] || cargo build --locked --quiet --bin mannequin
    MANNEQUIN_BIN="$(realpath "$bin")" "$venv/bin/python" -m pytest -q crates/python/tests
    ;;
  *) echo "usage: scripts/python.sh [install|test]" >&2; exit 2 ;;
esac
