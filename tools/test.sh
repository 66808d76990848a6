#!/usr/bin/env bash
# The README's test command: set-up (idempotent), then the whole test suite.
# Extra arguments go to pytest (e.g. tools/test.sh -k scene).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
. "$ROOT/tools/env.sh"   # localhost-only DDS, a domain id of this run's own
bash "$ROOT/tools/setup.sh"
cd "$ROOT"
set +e
"$ROOT/.venv/bin/python" -m pytest -q -p no:cacheprovider "$@" test
rc=$?
set -e
if [ "$rc" -eq 5 ]; then
  echo "[test] pytest collected no tests: that is a failure" >&2
  exit 1
fi
exit "$rc"
