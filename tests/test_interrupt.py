import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest

from albo.interrupt import call_interruptibly, sigint_raises, sigint_terminates


def test_returns_the_value_and_reraises_the_error():
    assert call_interruptibly(divmod, 7, 2) == (3, 1)
    with pytest.raises(ZeroDivisionError):
        call_interruptibly(divmod, 1, 0)


def test_handlers_are_restored():
    before = signal.getsignal(signal.SIGINT)
    with sigint_terminates():
        assert signal.getsignal(signal.SIGINT) in (signal.SIG_DFL, before)
        with sigint_raises():
            assert signal.getsignal(signal.SIGINT) is before
    assert signal.getsignal(signal.SIGINT) is before


def run_child(body: str) -> tuple[subprocess.Popen, float]:
    child = subprocess.Popen(
        [sys.executable, "-c", textwrap.dedent(body)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=os.environ,
    )
    assert child.stdout.readline().strip() == "started"
    time.sleep(0.3)
    child.send_signal(signal.SIGINT)
    start = time.monotonic()
    child.communicate(timeout=60)
    return child, time.monotonic() - start


# A C call that holds the GIL and never checks for signals: Python's handler cannot run
# until it returns (about a minute here), so only the default action ends it early.
GIL_HOLDING = "sum(range(3 * 10**9))"


def test_sigint_terminates_ends_a_gil_holding_call():
    child, _ = run_child(
        f"""
        from albo.interrupt import sigint_terminates
        with sigint_terminates():
            print("started", flush=True)
            {GIL_HOLDING}
        print("finished", flush=True)
        """
    )
    assert child.returncode == -signal.SIGINT


def test_call_interruptibly_raises_while_a_gil_releasing_call_runs():
    # threading.Lock.acquire in the worker blocks in C with the GIL released and would
    # never return: the main thread's short joins must deliver KeyboardInterrupt.
    child, _ = run_child(
        """
        import threading
        from albo.interrupt import call_interruptibly
        lock = threading.Lock()
        lock.acquire()
        print("started", flush=True)
        try:
            call_interruptibly(lock.acquire)
        except KeyboardInterrupt:
            print("interrupted", flush=True)
            raise SystemExit(130)
        """
    )
    assert child.returncode == 130
