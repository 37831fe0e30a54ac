#!/usr/bin/env bash
# Runs the whole sinav test suite from nothing: sets the workspace up (./setup.sh), sources it, and
# runs pytest over tests/ and every package's test/ directory. Extra arguments go to pytest,
# e.g. `./test.sh -k bags -x`.
set -eo pipefail
root="$(cd "$(dirname "$(readlink -f "${BASH_SOURCE[0]}")")" && pwd)"
"$root/setup.sh"
# setup.bash parses its own arguments (--help among them): source it without ours.
args=("$@")
set --
# shellcheck disable=SC1091
source "$root/devel/setup.bash"
cd "$root"
exec "$root/.venv/bin/python" -m pytest "${args[@]}"
