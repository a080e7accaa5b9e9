"""Prints this process's ignored-signal mask (``SigIgn`` of /proc/self/status) and exits: a stand-in node."""

from pathlib import Path

if __name__ == "__main__":
    print(next(ln for ln in Path("/proc/self/status").read_text().splitlines() if ln.startswith("SigIgn")))
