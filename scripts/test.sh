#!/usr/bin/env bash
# The README's test command (after scripts/install.sh): the whole suite, formal proofs included.
set -uo pipefail
cd "$(dirname "$0")/.."
PY=python3
[ -x .venv/bin/python ] && PY=.venv/bin/python
export PATH="$PWD/.venv/bin:$PATH"   # the qaccel console script, for tests that call it
export CI="${CI:-1}"                 # fixed hypothesis examples (tests/conftest.py)
# one worker per core (pytest-xdist), each test file kept on one worker (its module fixtures built once)
"$PY" -m pytest -q -p no:cacheprovider -n auto --dist loadfile "$@"
status=$?
# pytest exits 5 when it collected no tests: that is a failure here, not a pass.
if [ "$status" -eq 5 ]; then
  echo "scripts/test.sh: pytest collected no tests" >&2
  exit 1
fi
exit "$status"
