#!/usr/bin/env bash
# Re-record the Gymnasium oracle traces in tests/data/gym/ (see
# record_gym_traces.py). The virtualenv lives outside the repo; override its
# location with CLAUSAL_GYM_VENV.
set -euo pipefail

VENV="${CLAUSAL_GYM_VENV:-$HOME/.cache/clausal-gym-venv}"
HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"

if [ ! -x "$VENV/bin/python" ]; then
    python3 -m venv "$VENV"
    "$VENV/bin/pip" install --quiet 'gymnasium>=1,<2' numpy
fi

exec "$VENV/bin/python" "$HERE/record_gym_traces.py" "$@"
