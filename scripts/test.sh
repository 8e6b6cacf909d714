#!/usr/bin/env bash
# The test command of the README: install qaccel with its test extras, run the whole suite.
set -uo pipefail
cd "$(dirname "$0")/.."
python3 -m pip install -q -e '.[test]' || exit 1
python3 -m pytest -q -p no:cacheprovider "$@"
status=$?
# pytest exits 5 when it collected no tests: that is a failure here, not a pass.
if [ "$status" -eq 5 ]; then
  echo "scripts/test.sh: pytest collected no tests" >&2
  exit 1
fi
exit "$status"
