#!/usr/bin/env bash
# Create or reuse .venv at the repository root and install the project into it.
# Idempotent: a stamp file records the requirements already installed, so reruns take a second.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
venv="$root/.venv"
py="${PYTHON:-python3}"
if [ ! -x "$venv/bin/python" ]; then
  echo "setup: creating $venv" >&2
  "$py" -m venv "$venv"
fi
stamp="$venv/.auv_sync_ros-installed"
want="$(cat "$root/requirements.txt" "$root/setup.py" | sha256sum | cut -d' ' -f1)"
if [ ! -f "$stamp" ] || [ "$(cat "$stamp")" != "$want" ]; then
  echo "setup: installing requirements into $venv (first run takes about a minute)" >&2
  "$venv/bin/python" -m pip install --disable-pip-version-check -q -r "$root/requirements.txt"
  "$venv/bin/python" -m pip install --disable-pip-version-check -q --no-deps --no-build-isolation -e "$root"
  echo "$want" > "$stamp"
fi
# Byte-compile the package, as pip does for what it installs (not for an editable source tree):
# under PYTHONDONTWRITEBYTECODE every node process of every graph would otherwise compile the same
# modules again, ~0.07 CPU-s each (issue 24). Only the changed files are rewritten (~0.07 CPU-s when
# current); an error here is the tests' to report, not the setup's.
"$venv/bin/python" -m compileall -qq "$root/auv_sync_ros" || true
# The node executables are not on the venv's PATH (`auv-sync node NAME`; setup.py): an older
# install's generic `link`, `clock`, ... (pip console scripts importing our nodes) are removed.
for f in "$venv"/bin/*; do
  if [ -f "$f" ] && grep -q "^from auv_sync_ros\.nodes\." "$f" 2>/dev/null; then
    echo "setup: removing the old node script $f" >&2
    rm -f "$f"
  fi
done
