#!/usr/bin/env bash
# The whole test suite: lint (ruff), types (mypy), then pytest. Exit code 5 (no tests ran) is a failure.
# pytest runs on AUV_SYNC_TEST_WORKERS xdist workers (default 4; 0 = in this process), tests that share
# a graph or a fixture grouped onto one worker (--dist loadgroup; test/conftest.py). Extra arguments go
# to pytest; one that picks the workers itself (-n N, --numprocesses, -p no:xdist) replaces the default.
# The tiers and how to run them: docs/testing.md.
set -uo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$root/tools/setup-venv.sh" || exit 1
cd "$root"
export MPLBACKEND=Agg
.venv/bin/ruff check auv_sync_ros test || exit 1
.venv/bin/mypy auv_sync_ros || exit 1
workers="${AUV_SYNC_TEST_WORKERS:-4}"
for arg in "$@"; do
  case "$arg" in
    -n|-n[0-9a-z]*|--numprocesses|--numprocesses=*|no:xdist) workers="" ;;
  esac
done
parallel=()
if [ -n "$workers" ] && [ "$workers" != 0 ]; then
  parallel=(-n "$workers" --dist loadgroup)
fi
.venv/bin/python -m pytest "${parallel[@]}" "$@"
rc=$?
if [ "$rc" -eq 5 ]; then
  echo "test.sh: pytest collected no tests; that is a failure" >&2
  exit 1
fi
exit "$rc"
