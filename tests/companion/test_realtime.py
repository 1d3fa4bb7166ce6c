"""Real-time scheduling: granted where the OS permits (root), one warning line where not, a
CPU the process may not use refused in one line; off by default. Each case in a child process,
so that the test run itself never becomes SCHED_FIFO."""

import os
import subprocess
import sys

import pytest

from companion.cli import main
from companion.realtime import set_realtime

ROOT = os.geteuid() == 0
NOBODY = 65534
SYSTEM_PYTHON = "/usr/bin/python3"
"""What user nobody can run (the venv's interpreter may sit in root's home)."""
REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def _child(code: str, as_nobody: bool = False) -> subprocess.CompletedProcess:
    exe = SYSTEM_PYTHON if as_nobody else sys.executable
    return subprocess.run([exe, "-c", code], capture_output=True, text=True, timeout=60,
                          preexec_fn=(lambda: os.setuid(NOBODY)) if as_nobody else None,
                          cwd=REPO)


@pytest.mark.skipif(not ROOT, reason="SCHED_FIFO is granted to root")
def test_granted_where_permitted():
    cpu = sorted(os.sched_getaffinity(0))[-1]
    proc = _child("import os; from companion.realtime import set_realtime; "
                  f"print(set_realtime(3, {cpu})); print(os.sched_getscheduler(0) == "
                  f"os.SCHED_FIFO, os.sched_getparam(0).sched_priority, os.sched_getaffinity(0))")
    assert proc.returncode == 0, proc.stderr
    said, state = proc.stdout.splitlines()
    assert said == repr([f"pinned to CPU {cpu}", "SCHED_FIFO priority 3"])
    assert state == f"True 3 {{{cpu}}}"


@pytest.mark.skipif(ROOT and not os.access(SYSTEM_PYTHON, os.X_OK),
                    reason="as root the case needs a python user nobody can run")
def test_not_granted_is_one_warning_and_normal_priority():
    code = ("import os; from companion.realtime import set_realtime; "
            "print(set_realtime(5)); print(os.sched_getscheduler(0) == os.SCHED_OTHER)")
    proc = _child(code, as_nobody=ROOT)
    assert proc.returncode == 0, proc.stderr
    said, normal = proc.stdout.splitlines()
    assert "warning: SCHED_FIFO priority 5 not granted (Operation not permitted)" in said
    assert normal == "True"


def test_off_by_default_and_bad_values_refused(capsys):
    assert set_realtime() == []
    assert os.sched_getscheduler(0) == os.SCHED_OTHER
    for args, text in ((["--cpu", "4096"], "--cpu 4096: this process may use CPUs"),
                       (["--rt-priority", "0"], "--rt-priority 0: expected 1..99")):
        assert main(["--connect", "udpin:127.0.0.1:1", *args]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert err[0].startswith(f"companion: error: {text}"), err
