"""Ctrl-C during work on threads is raised by the main thread between two waits, never
inside a thread pool's locks (where it can leave one held and the pool's shutdown hung)."""

import os
import signal
import threading
import time

import pytest

from pamjoint.interrupts import POLL_S, deferred, run_on_threads


def test_a_ctrl_c_inside_the_block_is_raised_where_it_is_checked():
    told = []
    with deferred(lambda: told.append(1)) as interrupts:
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(0.05)  # the handler runs; nothing is raised here
        assert told == [1] and interrupts.interrupted
        with pytest.raises(KeyboardInterrupt):
            interrupts.check()
        interrupts.check()  # raised once
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_one_just_before_the_end_is_raised_at_the_end():
    with pytest.raises(KeyboardInterrupt):
        with deferred():
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.05)
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_ctrl_c_stops_work_on_threads_and_leaves_no_thread():
    stop, started = threading.Event(), threading.Event()

    def slow(k):
        started.set()
        while not stop.is_set():
            time.sleep(0.01)
        return k

    threading.Timer(0.0, lambda: (started.wait(), os.kill(os.getpid(), signal.SIGINT))).start()
    before = threading.active_count()
    t0 = time.perf_counter()
    with pytest.raises(KeyboardInterrupt):
        run_on_threads(slow, range(6), workers=2, stop=stop)
    assert stop.is_set() and time.perf_counter() - t0 < 1.0 + POLL_S
    time.sleep(0.05)  # the timer's own thread ends
    assert threading.active_count() <= before
    assert run_on_threads(lambda k: k * k, range(5), workers=2) == [0, 1, 4, 9, 16]


def test_outside_the_main_thread_nothing_changes():
    seen = []

    def body():
        with deferred() as interrupts:
            seen.append(signal.getsignal(signal.SIGINT) is signal.default_int_handler)
            interrupts.check()

    t = threading.Thread(target=body)
    t.start()
    t.join()
    assert seen == [True]


@pytest.mark.parametrize("delay", [0.3, 0.6, 1.0])
def test_ctrl_c_while_the_command_starts_is_one_line(delay):
    """SIGINT while ``pamjoint`` imports its modules (the first second): the one line of a
    later interrupt and exit 130, no traceback (Python's own start, the first ~0.1 s, is
    before any of pamjoint's code can run)."""
    import shutil
    import signal
    import subprocess
    import time

    exe = shutil.which("pamjoint") or pytest.skip("the pamjoint command is not installed")
    args = [exe, "cycle", "--p-nominal", "1.5e5", "--delta-p", "4e4", "--width", "0.1"]
    p = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(delay)
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=120)
    if p.returncode == 0:
        pytest.skip("the command had finished before the signal")
    if p.returncode == -signal.SIGINT and not err:
        # killed by the signal's default action without a word: it came while Python's
        # own start or end was in force (on a loaded machine the start can outlast the
        # delay, the end can meet it); an interrupt in pamjoint's code prints a line, and
        # one it let through would print a traceback
        pytest.skip("the signal came before Python's start or after its end")
    assert p.returncode == 130 and "Traceback" not in err, (p.returncode, err)
    lines = err.splitlines()  # exactly: no empty line either
    if len(lines) == 2 and lines[0].startswith("pamjoint: the numerical kernels run as Python"):
        lines = lines[1:]  # on an empty cache the work had started: the compile's notice
    assert lines == ["pamjoint: interrupted (nothing was kept)"], err


def test_a_file_left_to_the_collector_is_not_a_users_warning():
    """An interrupt inside an import can leave importlib's file for the collector, whose
    ResourceWarning (ignored by Python's own filters) must not become a line beside the
    interrupt's one: the command line shows the warnings a user can act on."""
    import click
    from click.testing import CliRunner

    from pamjoint.cli._base import _Group

    @click.group(cls=_Group)
    def group():
        pass

    @group.command()
    def leak():
        import warnings

        left = "unclosed file <_io.BufferedReader name='x.pyc'>"
        warnings.warn(left, ResourceWarning, stacklevel=1)
        warnings.warn("the cycle is slow", RuntimeWarning, stacklevel=1)

    result = CliRunner().invoke(group, ["leak"])
    assert result.exit_code == 0
    assert result.stderr.splitlines() == ["pamjoint: warning: the cycle is slow"]


def test_ctrl_c_while_python_ends_keeps_the_commands_answer():
    """A Ctrl-C after the command has answered, while Python ends (here a thread holds its
    end for 5 s; a first run's interpreter takes a fifth of a second to end), ends the
    process at once with the command's exit code and its answer: no traceback, and no
    death by the signal (exit -2) after the answer was printed."""
    import signal
    import subprocess
    import sys
    import time

    code = (
        "import sys, threading, time; threading.Thread(target=time.sleep, args=(5,)).start(); "
        "sys.argv = ['pamjoint', '--version']; from pamjoint.cli import program; program()"
    )
    p = subprocess.Popen(
        [sys.executable, "-c", code], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    answer = p.stdout.readline()  # the command has answered: Python is ending
    time.sleep(0.3)
    start = time.perf_counter()
    p.send_signal(signal.SIGINT)
    rest, err = p.communicate(timeout=30)
    assert (p.returncode, err) == (0, ""), err
    assert "pamjoint" in answer + rest
    assert time.perf_counter() - start < 2.0  # at once, not when the thread ends
