"""Sweeps across workers on a real PostgreSQL server: two ``synagent train -optimize``
processes on one study URL, one killed with SIGKILL in the middle of a trial.

The server is a throwaway cluster started here (``initdb`` + ``pg_ctl`` of Debian's
``postgresql`` package, which ``.ci/run`` installs) on a free loopback port; as root it runs as
the ``postgres`` system user (PostgreSQL refuses to run as root). The test skips, saying why,
where the server or the driver is not installed.
"""

from __future__ import annotations

import glob
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow


def _pg_bin(name: str) -> str | None:
    found = shutil.which(name)
    if found:
        return found
    versions = sorted(glob.glob(f"/usr/lib/postgresql/*/bin/{name}"))
    return versions[-1] if versions else None


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _missing(why: str) -> None:
    """Skip here; in CI (``CI=true``, where ``.ci/run`` installs both) fail instead."""
    if os.environ.get("CI") == "true":
        pytest.fail(f"{why}: .ci/run should have installed it")
    pytest.skip(why)


@pytest.fixture(scope="module")
def postgres_url():
    try:
        import psycopg  # noqa: F401
    except ImportError:
        _missing("the PostgreSQL driver (pip install 'sb3-synagent[postgres]') is absent")
    initdb, pg_ctl = _pg_bin("initdb"), _pg_bin("pg_ctl")
    if initdb is None or pg_ctl is None:
        _missing("the PostgreSQL server is not installed (apt-get install postgresql)")
    assert initdb is not None and pg_ctl is not None
    import tempfile

    # not under pytest's tmp (private to root): the server's user must reach its folder
    root = Path(tempfile.mkdtemp(prefix="synagent-pg-"))
    data = root / "data"
    prefix: list[str] = []
    if os.geteuid() == 0:  # the server refuses root: run it as the package's system user
        import pwd

        user = pwd.getpwnam("postgres")
        os.chown(root, user.pw_uid, user.pw_gid)
        prefix = ["runuser", "-u", "postgres", "--"]
    port = _free_port()
    run = {"check": True, "capture_output": True, "timeout": 120}
    subprocess.run([*prefix, initdb, "-D", str(data), "-A", "trust", "-U", "sweeper"], **run)
    options = f"-p {port} -k {root} -c listen_addresses=127.0.0.1"
    log = root / "server.log"
    pg = [*prefix, pg_ctl, "-D", str(data)]
    subprocess.run([*pg, "-o", options, "-l", str(log), "-w", "start"], **run)
    try:
        import psycopg

        with psycopg.connect(f"host=127.0.0.1 port={port} user=sweeper dbname=postgres") as c:
            c.autocommit = True
            c.execute("CREATE DATABASE optuna_test")
        yield f"postgresql+psycopg://sweeper@127.0.0.1:{port}/optuna_test"
    finally:
        subprocess.run([*pg, "-m", "immediate", "stop"], check=False, capture_output=True)
        shutil.rmtree(root, ignore_errors=True)


def _conf(tmp_path, dataset) -> Path:
    path = tmp_path / "sweep.yml"
    path.write_text(f"""
SynAgent/DuoImitation-v0:
  n_envs: 1
  policy: CentralValuePolicy
  policy_kwargs: {{net_arch: [16]}}
  env_kwargs: {{dataset: {dataset}, hands: none, action_mode: residual, max_episode_steps: 20}}
""")
    return path


def _worker(conf: Path, url: str, log_folder: Path, total: int) -> subprocess.Popen:
    argv = [sys.executable, "-m", "sb3_synagent.cli.main", "train", "--algo", "mappo"]
    argv += ["--env", "SynAgent/DuoImitation-v0", "-conf", str(conf), "-optimize"]
    argv += ["-n", "256", "--n-trials", str(total), "--max-total-trials", str(total)]
    argv += ["--n-evaluations", "1", "--sampler", "random", "--pruner", "none"]
    argv += ["--storage", url, "--study-name", "shared", "--heartbeat", "1"]
    argv += ["-f", str(log_folder), "--torch-threads", "1", "--device", "cpu"]
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    return subprocess.Popen(argv, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)


def test_two_workers_share_a_study_and_a_killed_workers_trial_is_failed(
    postgres_url, agent_dataset, tmp_path
):
    import optuna
    from optuna.trial import TrialState

    total = 6
    conf = _conf(tmp_path, agent_dataset.root)
    victim = _worker(conf, postgres_url, tmp_path / "a", total)
    survivor = _worker(conf, postgres_url, tmp_path / "b", total)
    storage = optuna.storages.RDBStorage(postgres_url)
    killed_trial = None
    deadline = time.monotonic() + 240
    while killed_trial is None and time.monotonic() < deadline:
        time.sleep(0.2)
        try:
            study = optuna.load_study(study_name="shared", storage=storage)
        except KeyError:  # not made yet
            continue
        for t in study.get_trials(deepcopy=False, states=(TrialState.RUNNING,)):
            if t.user_attrs.get("pid") == victim.pid:
                victim.send_signal(signal.SIGKILL)
                killed_trial = t.number
                break
    assert killed_trial is not None, "the first worker never ran a trial"
    victim.wait(timeout=30)
    out, _ = survivor.communicate(timeout=600)
    assert survivor.returncode == 0, out.decode()[-3000:]
    study = optuna.load_study(study_name="shared", storage=storage)
    by_number = {t.number: t for t in study.trials}
    # the killed trial stopped beating and was marked failed by the surviving worker
    assert by_number[killed_trial].state == TrialState.FAIL
    complete = [t for t in study.trials if t.state == TrialState.COMPLETE]
    assert len(complete) == total  # the study reached its count
    assert all(t.value is not None and t.user_attrs["host"] for t in complete)
    pids = {t.user_attrs["pid"] for t in study.trials}
    assert pids <= {victim.pid, survivor.pid} and survivor.pid in pids
    # nothing finished was lost: every complete trial of the killed worker is still there
    assert all(t.state in (TrialState.COMPLETE, TrialState.FAIL) for t in study.trials)
