"""Timing a whole child process, as a user runs a command."""

from __future__ import annotations

import os
import subprocess
import time


def timed_process(cmd: list[str], env: dict | None = None) -> tuple[float, float, int]:
    """Run ``cmd``; its wall time [s], peak resident memory [MiB] (the kernel's own
    accounting of that child, from ``wait4``) and exit code."""
    t = time.perf_counter()
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t
    proc.returncode = os.waitstatus_to_exitcode(status)
    return wall, usage.ru_maxrss / 1024.0, proc.returncode
