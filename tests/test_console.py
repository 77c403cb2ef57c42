import io
import subprocess
import sys
import warnings

import pytest

from albo.console import (
    BROKEN_PIPE_EXIT,
    Console,
    clean_warnings,
    format_warning,
    progress,
    quiet_broken_pipe,
)


class Terminal(io.StringIO):
    def isatty(self):
        return True


def test_a_warning_is_one_clean_line():
    stream = io.StringIO()
    with clean_warnings(Console(stream=stream)):
        warnings.warn("the mesh has 2 boundary loops\n(open surface)", UserWarning, stacklevel=1)
    assert stream.getvalue() == "albo: warning: the mesh has 2 boundary loops; (open surface)\n"
    assert ".py:" not in stream.getvalue()
    assert format_warning(UserWarning("x")) == "albo: warning: x"


def test_quiet_silences_warnings_and_notes_but_not_errors():
    stream = io.StringIO()
    console = Console(quiet=True, stream=stream)
    with clean_warnings(console):
        warnings.warn("boundary", UserWarning, stacklevel=1)
    console.note("backend")
    console.error("spectrum", "error: bad")
    assert stream.getvalue() == "albo spectrum: error: bad\n"


@pytest.mark.parametrize("stream_class", [io.StringIO, Terminal])
def test_progress_bars_only_on_a_terminal(stream_class):
    stream = stream_class()
    assert list(progress(range(3), console=Console(stream=stream), desc="x")) == [0, 1, 2]
    assert bool(stream.getvalue()) is (stream_class is Terminal)
    quiet = stream_class()
    list(progress(range(3), console=Console(quiet=True, stream=quiet)))
    assert quiet.getvalue() == ""


def test_a_closed_pipe_ends_quietly():
    script = (
        "from albo.console import quiet_broken_pipe\n"
        "with quiet_broken_pipe():\n"
        "    for i in range(10**6):\n"
        "        print(i)\n"
    )
    producer = subprocess.Popen(
        [sys.executable, "-c", script], stdout=subprocess.PIPE, stderr=subprocess.PIPE
    )
    producer.stdout.readline()
    producer.stdout.close()
    _, err = producer.communicate(timeout=60)
    assert producer.returncode == BROKEN_PIPE_EXIT
    assert err == b""


def test_broken_pipe_elsewhere_is_not_hidden():
    with pytest.raises(SystemExit) as caught, quiet_broken_pipe():
        raise BrokenPipeError
    assert caught.value.code == BROKEN_PIPE_EXIT
