#!/usr/bin/env bash
# The whole test suite: lint (ruff), types (mypy), then pytest. Exit code 5 (no tests ran) is a failure.
set -uo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$root/tools/setup-venv.sh" || exit 1
cd "$root"
export MPLBACKEND=Agg
.venv/bin/ruff check auv_sync_ros test || exit 1
.venv/bin/mypy auv_sync_ros || exit 1
.venv/bin/python -m pytest "$@"
rc=$?
if [ "$rc" -eq 5 ]; then
  echo "test.sh: pytest collected no tests; that is a failure" >&2
  exit 1
fi
exit "$rc"
