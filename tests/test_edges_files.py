"""files: atomic outputs on a real full disk, a real read-only folder, and concurrent writers.

The full and read-only filesystems are tiny tmpfs mounts (root only); where
mounting is not allowed the disk-full case runs under RLIMIT_FSIZE instead,
which the kernel enforces the same way (EFBIG rather than ENOSPC).
"""
import os
import subprocess
import sys
import textwrap
import uuid
from pathlib import Path

import pytest

from suspension_sim import budget
from suspension_sim.errors import SuspensionSimError, native_output_captured
from suspension_sim.files import AtomicFile, atomic_open, write_bytes, write_text


def _mount(path: Path, options: str) -> bool:
    path.mkdir(parents=True, exist_ok=True)
    return subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(path)],
                          capture_output=True).returncode == 0


@pytest.fixture
def tiny_fs(tmp_path):
    """A 64 KiB tmpfs: a disk that fills up for real."""
    where = tmp_path / "tiny"
    if os.geteuid() != 0 or not _mount(where, "size=64k"):
        pytest.skip("cannot mount a tmpfs here (not root)")
    yield where
    subprocess.run(["umount", str(where)], check=True)


def leftovers(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.endswith(".tmp"))


def one_line_error(fn) -> str:
    with pytest.raises(SuspensionSimError) as info:
        fn()
    assert "\n" not in str(info.value)
    return str(info.value)


def test_writes_are_complete_with_the_usual_mode_and_no_temporary_file(tmp_path):
    path = write_text(tmp_path / "a" / "b.txt", "héllo\n")
    assert path.read_text(encoding="utf-8") == "héllo\n"
    umask = os.umask(0)
    os.umask(umask)
    assert path.stat().st_mode & 0o777 == 0o666 & ~umask
    with atomic_open(tmp_path / "c.csv", "w", newline="") as f:
        f.write("a,b\r\n")
    assert (tmp_path / "c.csv").read_bytes() == b"a,b\r\n"
    assert leftovers(tmp_path) == [] and leftovers(tmp_path / "a") == []


def test_an_exception_while_writing_leaves_the_previous_file(tmp_path):
    path = write_text(tmp_path / "x.json", "old\n")
    with pytest.raises(RuntimeError):
        with atomic_open(path, "w") as f:
            f.write("new, half")
            raise RuntimeError("boom")
    assert path.read_text() == "old\n" and leftovers(tmp_path) == []
    with pytest.raises(KeyboardInterrupt):
        with atomic_open(path, "w") as f:
            f.write("new, half")
            raise KeyboardInterrupt
    assert path.read_text() == "old\n" and leftovers(tmp_path) == []


def test_a_full_disk_is_one_line_and_the_previous_file_survives(tiny_fs):
    path = write_bytes(tiny_fs / "run.mcap", b"previous" * 100)
    text = one_line_error(lambda: write_bytes(path, os.urandom(1 << 20)))
    assert text == f"{path}: cannot write (No space left on device)"
    assert path.read_bytes() == b"previous" * 100
    assert leftovers(tiny_fs) == []
    # a writer that outlives one block (the MCAP log's) fails the same way
    f = AtomicFile(tiny_fs / "other.mcap")
    with pytest.raises(OSError):
        f.file.write(os.urandom(1 << 20))
        f.file.flush()
    f.discard()
    assert leftovers(tiny_fs) == [] and path.read_bytes() == b"previous" * 100


def test_a_read_only_folder_is_one_line_and_the_previous_file_survives(tiny_fs):
    path = write_text(tiny_fs / "artifact.json", "{}\n")
    subprocess.run(["mount", "-o", "remount,ro", str(tiny_fs)], check=True)
    try:
        text = one_line_error(lambda: write_text(path, '{"K": 1}\n'))
        assert text == f"{path}: cannot write (Read-only file system)"
        assert path.read_text() == "{}\n"
    finally:
        subprocess.run(["mount", "-o", "remount,rw", str(tiny_fs)], check=True)


def test_a_file_size_limit_is_one_line_too(tmp_path):
    """Without root: RLIMIT_FSIZE, enforced by the kernel, in a child process."""
    path = tmp_path / "big.bin"
    path.write_bytes(b"previous")
    code = textwrap.dedent(f"""
        import resource, signal, sys
        from suspension_sim.files import write_bytes
        from suspension_sim.errors import SuspensionSimError
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (1 << 16, 1 << 16))
        try:
            write_bytes({str(path)!r}, b"x" * (1 << 20))
        except SuspensionSimError as exc:
            print(exc)
    """)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == f"{path}: cannot write (File too large)" and out.stderr == ""
    assert path.read_bytes() == b"previous" and leftovers(tmp_path) == []


WRITER = textwrap.dedent("""
    import sys
    from suspension_sim.files import write_bytes
    path, fill, n = sys.argv[1], sys.argv[2].encode(), int(sys.argv[3])
    for i in range(n):
        write_bytes(path, fill * (1 << 20))
""")


def test_two_writers_to_one_path_never_leave_a_mixed_file(tmp_path):
    """Two processes rewrite one 1 MiB file 30 times each while it is read back: every read is
    wholly one writer's content."""
    path = tmp_path / "shared.bin"
    write_bytes(path, b"0" * (1 << 20))
    env = dict(os.environ)
    writers = [subprocess.Popen([sys.executable, "-c", WRITER, str(path), fill, "30"], env=env)
               for fill in ("a", "b")]
    seen = set()
    while any(w.poll() is None for w in writers):
        data = path.read_bytes()
        assert len(data) == 1 << 20 and data == data[:1] * len(data)
        seen.add(data[:1])
    assert [w.returncode for w in writers] == [0, 0]
    data = path.read_bytes()
    assert data in (b"a" * (1 << 20), b"b" * (1 << 20))
    assert leftovers(tmp_path) == []
    assert seen <= {b"0", b"a", b"b"}


def test_native_stderr_is_captured_and_rust_backtrace_is_off(monkeypatch):
    monkeypatch.setenv("RUST_BACKTRACE", "full")
    r, w = os.pipe()
    saved = os.dup(2)
    os.dup2(w, 2)   # stand-in for the terminal
    try:
        with native_output_captured() as lines:
            os.write(2, b"thread '<unnamed>' panicked at src/solver.rs\nstack backtrace:\n")
            assert os.environ["RUST_BACKTRACE"] == "0"
        os.write(2, b"after\n")
    finally:
        os.dup2(saved, 2)
        os.close(saved)
        os.close(w)
    assert os.read(r, 1000) == b"after\n"
    os.close(r)
    assert lines == ["thread '<unnamed>' panicked at src/solver.rs", "stack backtrace:"]
    assert os.environ["RUST_BACKTRACE"] == "full"


def test_the_size_limit_names_the_estimate_and_the_option(monkeypatch):
    assert budget.check(1000, 50, 9) == 450_000
    text = one_line_error(lambda: budget.check(3.6e6, 60, 9, what="scenario s"))
    assert "3.6e+06 samples x 60 signals x 9 simulation(s) = 1.94e+09 values" in text
    assert "--max-values N" in text and budget.ENVIRONMENT in text
    assert "past the limit" in one_line_error(lambda: budget.check(float("inf"), 1, 1))
    assert "past the limit" in one_line_error(lambda: budget.check(float("nan"), 1, 1))
    monkeypatch.setenv(budget.ENVIRONMENT, "3e9")
    assert budget.check(3.6e6, 60, 9) == 1_944_000_000
    monkeypatch.setenv(budget.ENVIRONMENT, "lots")
    assert budget.ENVIRONMENT in one_line_error(budget.limit)


def test_two_runs_to_one_log_leave_one_whole_log(tmp_path):
    """Two ``suspension-sim run`` commands with different scenarios write the same ``-o`` at once, three
    times: both succeed, and the log is always one of them whole (it reads back with its metadata and
    attachments, ``inspect`` and ``replay`` accept it), never a mix, and no temporary file is left."""
    from scenario_files import REPO, lift_off
    from suspension_sim.log import read_log

    env = dict(os.environ, PYTHONPATH=str(REPO))
    scenarios = {}
    for name, fault in (("a", 0.1), ("b", 0.3)):
        path = tmp_path / f"{name}.toml"
        path.write_text(lift_off(f"writer {name}", fault, 0.5))
        scenarios[name] = path
    out = tmp_path / "shared.mcap"
    for trial in range(3):
        procs = [subprocess.Popen([sys.executable, "-m", "suspension_sim", "run", str(p), "-q", "-o", str(out)],
                                  env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
                 for p in scenarios.values()]
        errs = [p.communicate(timeout=600)[1] for p in procs]
        assert [p.returncode for p in procs] == [0, 0], errs
        log = read_log(out)
        assert log.attachments and "run" in log.metadata
        description = log.metadata["scenario"]["description"]
        assert ("writer a" in description) != ("writer b" in description), trial
        for command in ("inspect", "replay"):
            proc = subprocess.run([sys.executable, "-m", "suspension_sim", command, str(out)], env=env,
                                  capture_output=True, text=True, timeout=600)
            assert proc.returncode == 0, (command, proc.stderr)
        assert leftovers(tmp_path) == []
