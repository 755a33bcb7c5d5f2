#!/usr/bin/env bash
# The Python client's checks: installs clients/python (with Gymnasium and the test tools) into a
# virtualenv outside the repo, builds the server, then runs mypy --strict on the package and its
# pytest suite, whose live tests start the release binary on free ports.
#   tests/python/run.sh [extra pytest args]
set -euo pipefail
repo="$(cd "$(dirname "$0")/../.." && pwd)"
venv="${CLAUSAL_PYTHON_VENV:-${XDG_CACHE_HOME:-$HOME/.cache}/clausal-python-venv}"
if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv"
fi
# Reinstalled every run (the package is small), so the venv always holds this checkout's client.
"$venv/bin/pip" install --quiet --disable-pip-version-check "$repo/clients/python[gymnasium,test]"
cargo build --release --locked --quiet --manifest-path "$repo/Cargo.toml"
cd "$repo"
# The package's own configuration (strict, Python 3.10) is in clients/python/pyproject.toml.
"$venv/bin/mypy" --config-file clients/python/pyproject.toml --cache-dir "$venv/mypy-cache" \
  --strict clients/python/src
CLAUSAL_BIN="$repo/target/release/clausal" "$venv/bin/pytest" -q -p no:cacheprovider \
  clients/python/tests "$@"
