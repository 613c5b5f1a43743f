"""deploy.realtime.RealtimePriority: SCHED_FIFO for the loop's thread and, one priority
below, its helper threads, a short switch interval, or a reason why not."""

import os
import sys
import threading

import pytest

from wmr_design.deploy.realtime import SWITCH_INTERVAL, RealtimePriority

fifo = pytest.mark.skipif(not hasattr(os, "sched_setscheduler"), reason="no sched_setscheduler")


def _can_fifo() -> bool:
    try:
        with RealtimePriority(1) as rt:
            return rt.granted
    except OSError:
        return False


@fifo
def test_priority_zero_changes_nothing():
    before = os.sched_getscheduler(0)
    interval = sys.getswitchinterval()
    with RealtimePriority(0, helpers=[threading.current_thread()]) as rt:
        assert os.sched_getscheduler(0) == before
        assert sys.getswitchinterval() == interval
    assert rt.summary() == {"priority": 0, "granted": False, "problem": "",
                            "helper_priority": 0, "helpers": [], "switch_interval": interval}


class _Helper:
    """A thread that, when told, reports its own policy and priority, then ends."""

    def __init__(self, name: str) -> None:
        self.seen: list[tuple[int, int]] = []
        self._ask = threading.Event()
        self._told = threading.Event()
        self.thread = threading.Thread(target=self._run, name=name, daemon=True)
        self.thread.start()

    def _run(self) -> None:
        while True:
            self._ask.wait(5)
            self._ask.clear()
            self.seen.append((os.sched_getscheduler(0) & ~os.SCHED_RESET_ON_FORK,
                              os.sched_getparam(0).sched_priority))
            self._told.set()
            if len(self.seen) == 2:
                return

    def policy(self) -> tuple[int, int]:
        self._told.clear()
        self._ask.set()
        assert self._told.wait(5)
        return self.seen[-1]


@fifo
def test_helpers_run_fifo_one_below_and_get_their_policy_back():
    if not _can_fifo():
        pytest.skip("this user may not use SCHED_FIFO")
    helper = _Helper("helper")
    ended = threading.Thread(target=lambda: None, name="ended")
    ended.start()
    ended.join()
    interval = sys.getswitchinterval()
    with RealtimePriority(7, helpers=[helper.thread, ended]) as rt:
        assert helper.policy() == (os.SCHED_FIFO, 6)
        assert sys.getswitchinterval() == pytest.approx(SWITCH_INTERVAL)
    assert helper.policy() == (os.SCHED_OTHER, 0)
    assert sys.getswitchinterval() == interval
    summary = rt.summary()
    assert summary["granted"] and summary["helper_priority"] == 6
    assert summary["helpers"] == ["helper"]  # the ended thread is left alone
    assert summary["switch_interval"] == pytest.approx(SWITCH_INTERVAL)
    assert "helper_problem" not in summary


@fifo
def test_at_priority_one_the_helpers_keep_the_normal_scheduler():
    if not _can_fifo():
        pytest.skip("this user may not use SCHED_FIFO")
    helper = _Helper("helper")
    with RealtimePriority(1, helpers=[helper.thread]) as rt:
        assert helper.policy() == (os.SCHED_OTHER, 0)
        assert rt.granted and rt.summary()["helpers"] == []
    helper.policy()


@fifo
def test_the_calling_thread_alone_runs_fifo_and_gets_its_policy_back():
    if not _can_fifo():
        pytest.skip("this user may not use SCHED_FIFO")
    before = (os.sched_getscheduler(0), os.sched_getparam(0).sched_priority)
    other: list[int] = []
    started = threading.Event()
    done = threading.Event()

    def run():
        started.set()
        done.wait(5)
        other.append(os.sched_getscheduler(0))

    t = threading.Thread(target=run)
    t.start()  # started before: keeps the normal policy
    started.wait(5)
    with RealtimePriority(7) as rt:
        policy = os.sched_getscheduler(0)
        assert policy & ~os.SCHED_RESET_ON_FORK == os.SCHED_FIFO
        assert os.sched_getparam(0).sched_priority == 7 and rt.granted and rt.problem == ""
        done.set()
        t.join(5)
        # a child process does not inherit it
        pid = os.fork()
        if pid == 0:
            os._exit(0 if os.sched_getscheduler(0) == os.SCHED_OTHER else 1)
        _, status = os.waitpid(pid, 0)
        assert os.waitstatus_to_exitcode(status) == 0
    assert other == [before[0]]
    assert (os.sched_getscheduler(0), os.sched_getparam(0).sched_priority) == before


@fifo
def test_without_the_privilege_it_runs_on_and_says_why(monkeypatch):
    def refuse(*args):
        raise PermissionError(1, "Operation not permitted")

    monkeypatch.setattr(os, "sched_setscheduler", refuse)
    interval = sys.getswitchinterval()
    with RealtimePriority(10, helpers=[threading.current_thread()]) as rt:
        assert sys.getswitchinterval() == interval
    assert not rt.granted and "CAP_SYS_NICE" in rt.problem and "normal priority" in rt.problem
    assert rt.summary()["helpers"] == []


def test_an_out_of_range_priority_is_refused():
    with pytest.raises(ValueError, match="priority"):
        RealtimePriority(100)


def test_the_configuration_bounds_the_priority():
    from wmr_design.config import ConfigError
    from wmr_design.config.codec import from_toml_string

    assert from_toml_string("[deploy]\nrealtime_priority = 20\n").deploy.realtime_priority == 20
    with pytest.raises(ConfigError, match="realtime_priority"):
        from_toml_string("[deploy]\nrealtime_priority = 120\n")
