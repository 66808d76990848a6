#!/usr/bin/env bash
# The README's test command: set-up (idempotent), the linter, then the whole test suite.
# Extra arguments go to pytest (e.g. tools/test.sh -k scene; tools/test.sh -m "not ros" runs the
# core tests without ROS). Durations, the per-test timeout and the markers are in pytest.ini; a
# missing segman_msgs and a skipped test fail the run (test/conftest.py).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
. "$ROOT/tools/env.sh"   # localhost-only DDS, a domain id of this run's own
bash "$ROOT/tools/setup.sh"
cd "$ROOT"
set +e
# ruff: the configuration is ruff.toml; any finding fails the run (the tests still run first).
"$ROOT/.venv/bin/ruff" check --no-cache --output-format concise .
lint=$?
"$ROOT/.venv/bin/python" -m pytest -q -p no:cacheprovider "$@" test
rc=$?
# The shared-memory segments Fast DDS leaves behind for killed processes: the test harness removes
# its own children's (test/conftest.py); this also catches the node segman stress kills.
"$ROOT/.venv/bin/fastdds" shm clean >/dev/null 2>&1 || true
set -e
if [ "$rc" -eq 5 ]; then
  echo "[test] pytest collected no tests: that is a failure" >&2
  rc=1
fi
if [ "$lint" -ne 0 ]; then
  echo "[test] ruff check found problems (listed above; fix them or run .venv/bin/ruff check --fix)" >&2
  [ "$rc" -ne 0 ] || rc=1
fi
exit "$rc"
