#!/usr/bin/env bash
# The whole test suite: lint (ruff), types (mypy), then pytest. Exit code 5 (no tests ran) is a failure.
# pytest runs in two phases: every test but the `serial` ones on AUV_SYNC_TEST_WORKERS xdist workers
# (default 2; tests that share a graph or a fixture grouped onto one worker, --dist loadgroup;
# test/conftest.py), then the `serial` ones (bound to wall time: realtime graphs, stop deadlines)
# alone in one process. Extra arguments go to both phases (a `-m EXPR` is combined with the phase's);
# one that picks the workers itself (-n N, --numprocesses, -p no:xdist) or AUV_SYNC_TEST_WORKERS=0
# gives one plain pytest run instead. The tiers and how to run them: docs/testing.md.
set -uo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$root/tools/setup-venv.sh" || exit 1
cd "$root"
export MPLBACKEND=Agg
.venv/bin/ruff check auv_sync_ros test || exit 1
.venv/bin/mypy auv_sync_ros || exit 1
workers="${AUV_SYNC_TEST_WORKERS:-2}"
marks=""
args=()
while [ $# -gt 0 ]; do
  case "$1" in
    -n|-n[0-9a-z]*|--numprocesses|--numprocesses=*|no:xdist) workers=""; args+=("$1") ;;
    -m) marks="$2"; shift ;;
    *) args+=("$1") ;;
  esac
  shift
done
if [ -z "$workers" ] || [ "$workers" = 0 ]; then
  .venv/bin/python -m pytest ${marks:+-m "$marks"} "${args[@]}"
  rc=$?
  if [ "$rc" -eq 5 ]; then
    echo "test.sh: pytest collected no tests; that is a failure" >&2
    exit 1
  fi
  exit "$rc"
fi
both() { if [ -n "$marks" ]; then echo "($marks) and $1"; else echo "$1"; fi; }
.venv/bin/python -m pytest -n "$workers" --dist loadgroup -m "$(both 'not serial')" "${args[@]}"
rc1=$?
echo "test.sh: parallel phase done (rc $rc1); the serial phase runs the wall-time-bound tests alone" >&2
.venv/bin/python -m pytest -m "$(both serial)" "${args[@]}"
rc2=$?
if [ "$rc1" -eq 5 ] && [ "$rc2" -eq 5 ]; then
  echo "test.sh: pytest collected no tests; that is a failure" >&2
  exit 1
fi
for rc in "$rc1" "$rc2"; do
  if [ "$rc" -ne 0 ] && [ "$rc" -ne 5 ]; then
    exit "$rc"
  fi
done
exit 0
