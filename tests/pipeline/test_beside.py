"""Two trainings at once (:mod:`sb3_synagent.pipeline.beside`): the second one's work in
another process, its failure raised, and it never outlives the process that started it."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from sb3_synagent.pipeline.beside import beside


def _write_pid(path: Path) -> None:
    path.write_text(str(os.getpid()))


def _fail() -> None:
    raise ValueError("the baseline's config is wrong")


def test_the_work_runs_in_another_process_while_the_block_runs(tmp_path):
    out = tmp_path / "pid"
    with beside("a run", _write_pid, out):
        mine = os.getpid()
    assert out.exists() and int(out.read_text()) != mine


def test_a_failed_second_process_is_raised_naming_it():
    with pytest.raises(RuntimeError, match="the CooHOI-style baseline.*exit code 1"):
        with beside("the CooHOI-style baseline", _fail):
            pass


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    status = Path(f"/proc/{pid}/status")  # a killed child not yet reaped is a zombie
    return status.exists() and "zombie" not in status.read_text()


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="PR_SET_PDEATHSIG is Linux's")
def test_the_second_process_dies_with_a_killed_parent(tmp_path):
    pid_file = tmp_path / "pid"
    script = (
        "import sys, time\n"
        "from pathlib import Path\n"
        "from sb3_synagent.pipeline.beside import beside\n"
        "from tests.pipeline.test_beside import _write_pid_and_sleep\n"
        "if __name__ == '__main__':\n"
        "    with beside('a run', _write_pid_and_sleep, Path(sys.argv[1])):\n"
        "        time.sleep(60)\n"
    )
    root = Path(__file__).parents[2]
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(root), *sys.path])}
    parent = subprocess.Popen([sys.executable, "-c", script, str(pid_file)], cwd=root, env=env)
    try:
        for _ in range(300):  # the spawned process imports torch first: up to 30 s
            if pid_file.exists() and pid_file.read_text():
                break
            time.sleep(0.1)
        second = int(pid_file.read_text())
        assert _alive(second)
        parent.send_signal(signal.SIGKILL)
        parent.wait()
        for _ in range(100):
            if not _alive(second):
                break
            time.sleep(0.1)
        assert not _alive(second)
    finally:
        parent.kill()


def _write_pid_and_sleep(path: Path) -> None:
    _write_pid(path)
    time.sleep(60)
