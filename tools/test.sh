#!/usr/bin/env bash
# The whole test suite: lint (ruff), types (mypy), then pytest. Exit code 5 (no tests ran) is a failure.
# pytest runs in two phases: the graph tests but the `serial` ones on AUV_SYNC_TEST_WORKERS xdist
# workers (default 2; tests that share a graph or a fixture grouped onto one worker, --dist loadgroup;
# test/conftest.py), then the `serial` ones (bound to wall time: realtime graphs, stop deadlines)
# alone in one process, with the tests that start no graph (and the `background` ones) beside them at nice 10. Extra arguments go to both phases (a `-m EXPR` is combined with the phase's);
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
# Each phase's test times as JUnit XML (python tools/durations.py summarises them per file), and
# each phase's wall and CPU time on stderr: the suite is CPU-bound on 2 cores (docs/testing.md).
report="${AUV_SYNC_TEST_REPORT:-$root/.test-report}"
mkdir -p "$report" && rm -f "$report"/*.xml
TIMEFORMAT='test.sh: that pytest run took %R s wall, %U s user + %S s sys'
# The compiled core, at nice 10 beside the graph phase (which needs it nowhere): on a cold cache its
# one compile (~1 min, under the cache's lock) uses the CPU the graph phase leaves, not the lane
# beside the serial tests that needs it.
nice -n 10 .venv/bin/python -c 'from auv_sync_ros.core import fast; fast.warm_up()' &
warm=$!
# 1. The graph tests that are not bound to wall time, on the workers: they keep both cores busy.
time .venv/bin/python -m pytest -n "$workers" --dist loadgroup -m "$(both 'graph and not serial and not background')" \
  --junitxml="$report/graph.xml" "${args[@]}"
rc1=$?
wait "$warm" || echo "test.sh: warming up the compiled core failed; the tests that need it compile it" >&2
echo "test.sh: graph phase done (rc $rc1); the serial tests run alone, the tests without a graph (and the background ones) beside them at nice 10" >&2
# 2. The wall-time-bound tests alone in one process, and beside them the tests without a graph at
# nice 10: those only take the CPU the serial tests leave (about a core: a realtime graph keeps one
# busy; their graph nodes run at SCHED_RR or at nice 0), so the serial tests see the machine they
# would see alone and the suite does not wait for them with a core to spare.
log="$(mktemp "${TMPDIR:-/tmp}/auv_sync_ros-test-nograph.XXXXXX")"
# The `background` graph tests (no timing asserted, no SCHED_RR: the quick bench) go with them.
( time nice -n 10 .venv/bin/python -m pytest -n "$workers" --dist loadgroup \
  -m "$(both '(not graph or background) and not serial')" --junitxml="$report/nograph.xml" "${args[@]}" ) >"$log" 2>&1 &
nograph=$!
trap 'kill "$nograph" 2>/dev/null; rm -f "$log"' EXIT
# In a subshell: bash's `time` counts every child reaped meanwhile, the lane above included.
( time .venv/bin/python -m pytest -m "$(both serial)" --junitxml="$report/serial.xml" "${args[@]}" )
rc2=$?
wait "$nograph"
rc3=$?
echo "test.sh: serial phase done (rc $rc2); the tests without a graph and the background ones (rc $rc3), run beside it:" >&2
cat "$log"
if [ "$rc1" -eq 5 ] && [ "$rc2" -eq 5 ] && [ "$rc3" -eq 5 ]; then
  echo "test.sh: pytest collected no tests; that is a failure" >&2
  exit 1
fi
for rc in "$rc1" "$rc2" "$rc3"; do
  if [ "$rc" -ne 0 ] && [ "$rc" -ne 5 ]; then
    exit "$rc"
  fi
done
exit 0
