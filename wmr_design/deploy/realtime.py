"""Real-time scheduling of deploy's control loop (``[deploy] realtime_priority``).

On a robot PC that also runs the camera, the vision thread, the operator's view and
perhaps a browser, the 1 ms loop of ``deploy`` is a normal process among others: the
kernel's fair scheduler lets any of them run first, and the loop's period jitters by
milliseconds.  The usual answer on Linux (as the ROS 2 real-time guidelines give it) is
the ``SCHED_FIFO`` policy for the thread that keeps the period: it then runs as soon as
its sleep ends, ahead of every normal thread.

For a Python loop that is not enough.  The loop's thread shares the interpreter lock
with deploy's other Python threads (vision, camera grab, link reader, the view's frame
thread), and it must take the lock back after every sleep.  If the thread holding it
runs under the normal scheduler, any other process (an operator's browser, the view's
HTTP clients, a plain CPU load) can preempt that thread while it holds the lock, and the
real-time loop then waits, not for the CPU, but for a normal thread to be given the CPU
again: a priority inversion the kernel cannot see (the lock is a condition variable, not
a priority-inheriting mutex).  Profiled with two page-like clients, the loop's thread
never waited on the run queue; its late samples were all spent re-taking the lock after
``time.sleep``, and they grew with the load of the machine, whatever caused it
(``benchmarks/view_overhead.py``: its ``2 loads`` condition does the same as
``2 clients`` without touching the view).  So, besides the loop's thread:

- the *helper* threads given to :class:`RealtimePriority` (deploy's other Python
  threads, which take the lock) run under ``SCHED_FIFO`` one priority below the loop:
  no normal process preempts them while they hold the lock, and the loop still
  preempts them.  Each of them blocks on its own input (a camera frame, serial
  bytes, a request of the view), and the timing budget refuses a pose detection
  slower than the camera period, so none keeps a core busy; the kernel's real-time
  throttling still bounds them;
- the interpreter's switch interval (``sys.setswitchinterval``, 5 ms by default: how
  long a thread waiting for the lock lets a running holder go on before asking it to
  drop it) is :data:`SWITCH_INTERVAL` while the loop runs, so a helper in a long
  stretch of Python code hands the lock over within that time.

:class:`RealtimePriority` gives ``SCHED_FIFO`` at the configured priority to the
*calling thread* (the loop; threads it starts later inherit it, so start them first)
and to the helpers, with ``SCHED_RESET_ON_FORK`` so no process they start inherits it,
and restores every policy and the switch interval on leaving.  The kernel's real-time
throttling (``/proc/sys/kernel/sched_rt_runtime_us``, 95 % by default) keeps a loop that
never sleeps from freezing the machine.  Without the privilege (``CAP_SYS_NICE``, or an
``rtprio`` limit in ``/etc/security/limits.conf``) nothing changes and
:attr:`RealtimePriority.problem` says why: the run goes on at normal priority and its
``summary.json`` records it.  At priority 1 there is no lower real-time priority: the
helpers keep the normal scheduler.
"""

from __future__ import annotations

import os
import sys
import threading
from collections.abc import Iterable
from typing import Any

__all__ = ["RealtimePriority", "SWITCH_INTERVAL"]

#: The interpreter's switch interval while the loop runs under ``SCHED_FIFO`` [s].
SWITCH_INTERVAL = 2e-4


def _fifo(tid: int, priority: int) -> None:
    os.sched_setscheduler(tid, os.SCHED_FIFO | os.SCHED_RESET_ON_FORK,
                          os.sched_param(priority))


class RealtimePriority:
    """``SCHED_FIFO`` at ``priority`` for the calling thread (a context manager), one
    below for the ``helpers``, and a short switch interval (see the module docstring).

    Parameters
    ----------
    priority : int
        1-99, or 0 for none (every thread keeps its policy, the switch interval stays).
    helpers : iterable of threading.Thread
        The process's other Python threads (started already); those not alive on entry
        are left alone.

    Attributes
    ----------
    granted : bool
        Whether the calling thread runs under ``SCHED_FIFO``.
    problem : str
        Why not, when it was asked for ('' otherwise).
    helper_priority : int
        The helpers' priority (0: they keep their policy).
    helpers_granted : list of str
        Names of the helper threads put under ``SCHED_FIFO``.
    helper_problem : str
        Why a helper thread alive on entry was refused ('' otherwise).
    switch_interval : float
        The interpreter's switch interval the loop runs with [s].
    """

    def __init__(self, priority: int, helpers: Iterable[threading.Thread] = ()) -> None:
        if not 0 <= int(priority) <= 99:
            raise ValueError(f"priority: expected 0 (none) or 1-99, got {priority!r}")
        self.priority = int(priority)
        self.helper_priority = max(0, self.priority - 1)
        self.helpers = tuple(helpers)
        self.granted = False
        self.problem = ""
        self.helpers_granted: list[str] = []
        self.helper_problem = ""
        self.switch_interval = sys.getswitchinterval()
        self._previous: tuple[int, Any] | None = None
        self._helper_previous: list[tuple[int, int, Any]] = []
        self._interval: float | None = None

    def __enter__(self) -> RealtimePriority:
        if self.priority == 0:
            return self
        if not hasattr(os, "sched_setscheduler"):
            self.problem = "SCHED_FIFO is not available on this system"
            return self
        previous = (os.sched_getscheduler(0), os.sched_getparam(0))
        try:
            _fifo(0, self.priority)
        except PermissionError:
            self.problem = ("SCHED_FIFO needs CAP_SYS_NICE or an rtprio limit "
                            "(/etc/security/limits.conf); the loop runs at normal priority")
            return self
        except OSError as exc:
            self.problem = f"SCHED_FIFO refused ({exc}); the loop runs at normal priority"
            return self
        self.granted = True
        self._previous = previous
        self._interval = sys.getswitchinterval()
        sys.setswitchinterval(SWITCH_INTERVAL)
        self.switch_interval = sys.getswitchinterval()
        if self.helper_priority:
            self._promote_helpers()
        return self

    def _promote_helpers(self) -> None:
        for thread in self.helpers:
            tid = thread.native_id
            if tid is None or not thread.is_alive():
                continue
            try:
                previous = (os.sched_getscheduler(tid), os.sched_getparam(tid))
                _fifo(tid, self.helper_priority)
            except OSError as exc:  # gone meanwhile, or refused
                if thread.is_alive():
                    self.helper_problem = f"helper thread {thread.name}: SCHED_FIFO refused ({exc})"
                continue
            self._helper_previous.append((tid, *previous))
            self.helpers_granted.append(thread.name)

    def __exit__(self, *exc: object) -> None:
        for tid, policy, param in self._helper_previous:
            try:
                os.sched_setscheduler(tid, policy, param)
            except OSError:
                pass  # the thread has ended
        self._helper_previous = []
        if self._interval is not None:
            sys.setswitchinterval(self._interval)
            self._interval = None
        if self._previous is not None:
            policy, param = self._previous
            os.sched_setscheduler(0, policy, param)
            self._previous = None

    def summary(self) -> dict[str, Any]:
        """``priority``, ``granted``, ``problem``, ``helper_priority``, ``helpers`` (the
        names granted), ``switch_interval`` [s] and, when one was refused,
        ``helper_problem``, for ``summary.json``."""
        return {"priority": self.priority, "granted": self.granted, "problem": self.problem,
                "helper_priority": self.helper_priority if self.helpers_granted else 0,
                "helpers": list(self.helpers_granted),
                "switch_interval": self.switch_interval,
                **({"helper_problem": self.helper_problem} if self.helper_problem else {})}
