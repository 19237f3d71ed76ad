"""Training on a real multi-node Ray cluster: a head and a worker node started as separate processes, each with
its own CPU, `lifelong train --executor ray` pointed at it by RAY_ADDRESS, and a worker node killed mid-batch.

The cluster runs in a network namespace of its own (`unshare -n`) that holds only the loopback interface, so
that Ray, which advertises a node's primary address, talks to 127.0.0.1 alone; and in a process namespace of its
own (`-p --mount-proc`), so that its `ray stop --force` stops this cluster only, not the local Ray of another
test running beside it (the likely end of a raylet that died with no log line, in a loaded clean-clone run)."""

import os
import shutil
import sqlite3
import subprocess
import sys
import tempfile
import textwrap
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow  # make test-fast leaves these out

BIN = Path(sys.executable).parent
WORKER_PORT = 52000


def cluster(tmp_path: Path, body: str) -> subprocess.CompletedProcess:
    """Run ``body`` (bash) with a two-node cluster up at $RAY_ADDRESS, in a loopback-only namespace."""
    pytest.importorskip("ray", reason="the 'ray' extra is not installed")
    if os.geteuid() != 0 or shutil.which("unshare") is None or shutil.which("ip") is None:
        pytest.skip("a loopback-only network namespace needs root, unshare and ip")
    temp = tempfile.mkdtemp(prefix="ray", dir="/tmp")  # Ray's own files (short: they hold socket paths)
    script = tmp_path / "cluster.sh"
    script.write_text(textwrap.dedent(f"""\
        set -u
        ip link set lo up
        export RAY_USAGE_STATS_ENABLED=0 RAY_ADDRESS=127.0.0.1:6379
        # Ray >= 2.61 requires a token for every cluster; a fresh machine has none in ~/.ray, so the cluster
        # and its client share one of their own (older Rays ignore both variables)
        export RAY_AUTH_MODE=token RAY_AUTH_TOKEN_PATH={temp}/auth_token
        {sys.executable} -c "import secrets; print(secrets.token_hex(32))" > {temp}/auth_token
        {BIN}/ray start --head --node-ip-address 127.0.0.1 --port 6379 --num-cpus 1 --include-dashboard=false \\
            --temp-dir {temp} --disable-usage-stats > {tmp_path}/head.log 2>&1
        {BIN}/ray start --address 127.0.0.1:6379 --node-ip-address 127.0.0.1 --num-cpus 1 \\
            --node-manager-port {WORKER_PORT} --disable-usage-stats > {tmp_path}/worker.log 2>&1
        {body}
        status=$?
        {BIN}/ray stop --force > /dev/null 2>&1
        exit $status
        """))
    try:
        return subprocess.run(["unshare", "-n", "-p", "-f", "--mount-proc", "--", "bash", str(script)],
                              capture_output=True, text=True, cwd=tmp_path)
    finally:
        shutil.rmtree(temp, ignore_errors=True)


def runs(db: Path) -> list[tuple[int, str]]:
    with sqlite3.connect(db) as con:
        return con.execute("SELECT skill_id, machine FROM runs ORDER BY skill_id").fetchall()


def test_jobs_run_on_more_than_one_node(tmp_path):
    db = tmp_path / "kb.db"
    r = cluster(tmp_path, f"{BIN}/lifelong --db {db} train p1 --trials 4 --episodes 2 --steps 4000 --executor ray")
    assert r.returncode == 0, r.stderr[-3000:]
    stored = runs(db)
    nodes = {machine.split("ray-node ")[1] for _, machine in stored}
    assert len(stored) == 4 and len(nodes) == 2, stored


def test_a_worker_node_killed_mid_batch_loses_nothing_that_finished(tmp_path):
    db, logs = tmp_path / "kb.db", tmp_path / "logs"
    body = f"""
        {BIN}/lifelong --db {db} train p1 --trials 4 --episodes 200 --steps 5000 --executor ray \\
            --log-dir {logs} > {tmp_path}/train.out 2> {tmp_path}/train.err &
        train=$!
        # wait for progress (two runs logging), not for a fixed time: a loaded machine is only slower
        until [ "$(ls {logs} 2>/dev/null | wc -l)" -ge 2 ] || ! kill -0 $train 2>/dev/null; do sleep 0.1; done
        sleep 1
        pkill -9 -f "node.manager.port={WORKER_PORT}"   # the worker node's raylet and its workers
        echo "killed $?"
        wait $train
        echo "train exit $?"
    """
    r = cluster(tmp_path, body)
    assert r.returncode == 0, r.stderr[-3000:]
    assert "killed 0" in r.stdout  # two jobs had started, one per node (a CPU each): the worker's was running
    exit_code = int(r.stdout.strip().splitlines()[-1].split()[-1])
    stored = runs(db)
    err = (tmp_path / "train.err").read_text()
    if exit_code == 0:  # Ray retried the lost jobs on the node that lived
        assert len(stored) == 4
    else:  # or gave up on them: each reported against its task, the finished ones stored
        assert exit_code == 1 and "lost on the Ray cluster" in err and len(stored) == 4 - err.count("lost on")
    assert "Traceback" not in err
    with sqlite3.connect(db) as con:  # every stored skill is whole: weights, run and all
        assert con.execute("SELECT COUNT(*) FROM skills").fetchone()[0] == len(stored)
        assert con.execute("SELECT COUNT(*) FROM skills WHERE length(actor_weights) = 0").fetchone()[0] == 0
