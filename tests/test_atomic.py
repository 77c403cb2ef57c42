import errno
import os
import signal
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from albo.atomic import atomic_open, atomic_path, temporary_name


def leftovers(folder):
    return sorted(p.name for p in folder.iterdir() if p.name.startswith("."))


def test_writes_the_complete_file_at_the_final_path(tmp_path):
    target = tmp_path / "spec.npz"
    with atomic_path(target) as tmp:
        assert tmp.parent == tmp_path and tmp.suffix == ".npz" and tmp != target
        np.savez(tmp, values=np.arange(3.0))
    assert np.array_equal(np.load(target)["values"], np.arange(3.0))
    assert leftovers(tmp_path) == []


def test_temporary_name_keeps_the_suffix_so_savez_adds_nothing(tmp_path):
    name = temporary_name(tmp_path / "x.npz")
    assert name.name.startswith(".x.npz.tmp-") and name.suffix == ".npz"
    assert temporary_name(tmp_path / "x.npz") != name


def test_full_disk_leaves_the_previous_file_and_no_temporary(tmp_path):
    target = tmp_path / "out.csv"
    target.write_text("previous\n")

    with pytest.raises(OSError) as caught, atomic_open(target) as handle:
        handle.write("half a tab")
        raise OSError(errno.ENOSPC, "No space left on device")
    assert caught.value.errno == errno.ENOSPC
    assert target.read_text() == "previous\n"
    assert leftovers(tmp_path) == []


def test_a_writer_that_writes_nothing_is_an_error(tmp_path):
    with (
        pytest.raises(FileNotFoundError, match="nothing was written"),
        atomic_path(tmp_path / "x.npz"),
    ):
        pass
    assert list(tmp_path.iterdir()) == []


def test_atomic_open_refuses_read_and_append_modes(tmp_path):
    with pytest.raises(ValueError, match="mode"), atomic_open(tmp_path / "x", "a"):
        pass


@pytest.mark.parametrize("terminating", [False, True], ids=["python-handler", "cli-mode"])
def test_ctrl_c_while_saving_leaves_the_previous_file(tmp_path, terminating):
    target = tmp_path / "spec.npz"
    np.savez(target, values=np.zeros(2))
    before = target.read_bytes()
    script = textwrap.dedent(
        f"""
        import contextlib, sys, time
        import numpy as np
        from albo.atomic import atomic_path
        from albo.interrupt import sigint_terminates
        outer = sigint_terminates() if {terminating} else contextlib.nullcontext()
        with outer:
            try:
                with atomic_path({str(target)!r}) as tmp:
                    with open(tmp, "wb") as handle:
                        handle.write(b"PK" * 1000)
                        handle.flush()
                        print("writing", flush=True)
                        time.sleep(60)
            except KeyboardInterrupt:
                print("interrupted", flush=True)
                sys.exit(130)
        """
    )
    child = subprocess.Popen(
        [sys.executable, "-c", script], stdout=subprocess.PIPE, text=True, env=os.environ
    )
    assert child.stdout.readline().strip() == "writing"
    child.send_signal(signal.SIGINT)
    out, _ = child.communicate(timeout=30)
    assert child.returncode == 130 and "interrupted" in out
    assert target.read_bytes() == before
    assert leftovers(tmp_path) == []
