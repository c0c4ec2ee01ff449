#!/usr/bin/env bash
# Runs the Python client's tests against real stack processes.
#
# From a fresh clone with only PyPI (and crates.io) reachable: creates the
# virtual environment clients/python/.venv with the pinned iceoryx2 bindings
# and pytest, builds the Rust binaries the tests start, and runs pytest.
# Extra arguments go to pytest (e.g. `-k layout`, `-x`).
#
# Environment: PYTHON (interpreter for the venv, default python3),
# CARGO_BUILD_ARGS (extra cargo build arguments, e.g. --locked),
# MFNAV_BIN (an mfnav binary to use instead of target/debug/mfnav).
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
repo="$(cd "$here/../.." && pwd)"
venv="$here/.venv"
python="${PYTHON:-python3}"

if [ ! -x "$venv/bin/python" ]; then
    echo "== creating $venv"
    "$python" -m venv "$venv"
fi
echo "== installing the pinned Python packages"
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check \
    -r "$here/requirements.txt" -r "$here/requirements-test.txt"
echo "== installing the mfnav-client package (pip install clients/python)"
# A copy, not an editable install: the tests must see what users get.
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check \
    --force-reinstall --no-deps "$here"
rm -rf "$here/build" "$here"/*.egg-info

echo "== building the stack binaries"
# shellcheck disable=SC2086
(cd "$repo" && cargo build ${CARGO_BUILD_ARGS:-} -p mfnav -p mfnav-estimator -p mfnav-navigator -p mfnav-drivers)

echo "== pytest"
cd "$here"
# The pytest script, not `python -m pytest`: that would put the current
# directory (the checkout) on sys.path ahead of the installed package.
exec "$venv/bin/pytest" "$@"
