"""Atomic writes leave either the old file or the new one, never a part, and no temp files."""

from __future__ import annotations

import pytest

from retarget.atomic import atomic_write, atomic_write_text


def test_text_lands_whole_with_its_line_ends(tmp_path):
    path = tmp_path / "sub" / "a.txt"
    atomic_write_text(path, "one\r\ntwo\n")
    assert path.read_bytes() == b"one\r\ntwo\n"
    assert [p.name for p in path.parent.iterdir()] == ["a.txt"]


def test_a_failing_writer_keeps_the_old_file_and_leaves_no_temp(tmp_path):
    path = tmp_path / "b.bin"
    path.write_bytes(b"old")

    def broken(stream):
        stream.write(b"half")
        raise RuntimeError("disk on fire")

    with pytest.raises(RuntimeError, match="disk on fire"):
        atomic_write(path, broken)
    assert path.read_bytes() == b"old"
    assert [p.name for p in tmp_path.iterdir()] == ["b.bin"]


# --- the checks made before any work, and failures of the system -------------------------------

import errno  # noqa: E402
import os  # noqa: E402
import resource  # noqa: E402
import signal  # noqa: E402
import stat  # noqa: E402
import sys  # noqa: E402

from retarget.atomic import check_distinct, check_writable  # noqa: E402
from retarget.errors import OutputPathError, OutputWriteError  # noqa: E402


def test_a_new_file_gets_the_mode_of_an_ordinary_write(tmp_path):
    old = os.umask(0o022)
    try:
        atomic_write_text(tmp_path / "new.txt", "x")
    finally:
        os.umask(old)
    assert stat.S_IMODE((tmp_path / "new.txt").stat().st_mode) == 0o644  # mkstemp alone gives 0600
    kept = tmp_path / "kept.txt"
    kept.write_text("old")
    kept.chmod(0o640)
    atomic_write_text(kept, "new")
    assert stat.S_IMODE(kept.stat().st_mode) == 0o640


def test_a_system_write_error_is_one_output_write_error_and_leaves_nothing(tmp_path):
    path = tmp_path / "full.bin"

    def disk_full(stream):
        stream.write(b"part")
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    with pytest.raises(OutputWriteError) as info:
        atomic_write(path, disk_full)
    assert str(info.value) == f"{path}: cannot write: No space left on device; nothing was written"
    assert info.value.exit_code == 3
    assert list(tmp_path.iterdir()) == []


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="needs RLIMIT_FSIZE semantics of Linux")
def test_a_file_size_limit_of_the_system_fails_the_write_and_leaves_nothing(tmp_path):
    """A real refusal by the kernel (RLIMIT_FSIZE, the way a full disk refuses) in a child."""
    path = tmp_path / "big.bin"
    pid = os.fork()
    if pid == 0:  # child: 4 kB limit, SIGXFSZ ignored so that write() fails with EFBIG
        code = 1
        try:
            signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
            resource.setrlimit(resource.RLIMIT_FSIZE, (4096, 4096))
            atomic_write(path, lambda stream: stream.write(b"x" * 100_000))
        except OutputWriteError as exc:
            code = 0 if "File too large" in str(exc) else 3
        except BaseException:
            code = 2
        finally:
            os._exit(code)
    _, status = os.waitpid(pid, 0)
    assert os.waitstatus_to_exitcode(status) == 0
    assert list(tmp_path.iterdir()) == []


def test_check_writable_accepts_new_files_in_new_folders(tmp_path):
    assert check_writable(tmp_path / "a" / "b" / "out.npz") == tmp_path / "a" / "b" / "out.npz"
    assert list(tmp_path.iterdir()) == []  # the probe is gone, no folder was made


def test_check_writable_refuses_a_folder_a_path_under_a_file_and_a_fifo(tmp_path):
    with pytest.raises(OutputPathError, match="is an existing folder"):
        check_writable(tmp_path)
    plain = tmp_path / "plain.txt"
    plain.write_text("x")
    with pytest.raises(OutputPathError, match=f"{plain} is a file, not a folder"):
        check_writable(plain / "sub" / "out.npz")
    fifo = tmp_path / "pipe.npz"
    os.mkfifo(fifo)
    with pytest.raises(OutputPathError, match="special file"):
        check_writable(fifo)


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_check_writable_refuses_a_read_only_folder(tmp_path):
    folder = tmp_path / "ro"
    folder.mkdir()
    folder.chmod(0o500)
    try:
        with pytest.raises(OutputPathError, match="cannot write in"):
            check_writable(folder / "out.npz")
    finally:
        folder.chmod(0o700)


@pytest.mark.skipif(not sys.platform.startswith("linux") or os.geteuid() != 0, reason="root on Linux only")
def test_check_writable_probes_where_permission_bits_do_not_tell(tmp_path):
    # sysfs refuses new files even to root, whom os.access always says yes.
    assert os.access("/sys", os.W_OK)
    with pytest.raises(OutputPathError, match="cannot write in /sys"):
        check_writable("/sys/out.npz")


def test_check_distinct_refuses_twice_and_the_input(tmp_path):
    clip = tmp_path / "in.bvh"
    clip.write_text("x")
    with pytest.raises(OutputPathError, match="given twice"):
        check_distinct([tmp_path / "a.npz", tmp_path / "sub" / ".." / "a.npz"])
    with pytest.raises(OutputPathError, match="is the input"):
        check_distinct([tmp_path / "a.npz", tmp_path / "." / "in.bvh"], [clip])
    check_distinct([tmp_path / "a.npz", tmp_path / "b.npz"], [clip])
