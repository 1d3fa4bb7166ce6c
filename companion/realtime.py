"""Real-time scheduling of the companion process, off by default: a SCHED_FIFO priority
(``--rt-priority N``, 1..99) and CPU affinity (``--cpu N``). Linux grants SCHED_FIFO to root
or a process with CAP_SYS_NICE (or an RLIMIT_RTPRIO above 0); where it is not granted, or the
platform has no such call, the companion says so in one line and flies at normal priority.
A CPU the process may not use is a user's mistake (ValueError: one line, exit 2)."""

from __future__ import annotations

import os

RT_PRIORITY_RANGE = (1, 99)


def set_realtime(rt_priority: int | None = None, cpu: int | None = None) -> list[str]:
    """Apply what is asked (None: leave it); returns the lines to say (what was set, or why
    not)."""
    said = []
    if cpu is not None:
        allowed = sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else None
        if allowed is None:
            said.append(f"warning: --cpu {cpu} ignored: this platform has no CPU affinity")
        elif cpu not in allowed:
            raise ValueError(f"--cpu {cpu}: this process may use CPUs {allowed} only")
        else:
            os.sched_setaffinity(0, {cpu})
            said.append(f"pinned to CPU {cpu}")
    if rt_priority is not None:
        lo, hi = RT_PRIORITY_RANGE
        if not lo <= rt_priority <= hi:
            raise ValueError(f"--rt-priority {rt_priority}: expected {lo}..{hi}")
        if not hasattr(os, "sched_setscheduler"):
            said.append(f"warning: --rt-priority {rt_priority} ignored: this platform has no "
                        "SCHED_FIFO")
            return said
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(rt_priority))
            said.append(f"SCHED_FIFO priority {rt_priority}")
        except OSError as exc:
            said.append(f"warning: SCHED_FIFO priority {rt_priority} not granted "
                        f"({exc.strerror}): flying at normal priority (needs root or "
                        "CAP_SYS_NICE, e.g. setcap cap_sys_nice+ep on the interpreter)")
    return said
