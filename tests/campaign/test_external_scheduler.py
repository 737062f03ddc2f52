"""A campaign on an existing Dask cluster: a separately started ``dask scheduler`` and two
``dask worker`` processes on this machine, each in its own working directory, give the same
results as the LocalCluster (docs/campaign.md, how a large campaign runs)."""

from __future__ import annotations

import socket
import subprocess
import sys
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from k2gen.campaign.run import run_campaign

SAMPLES, SEED, CHUNK = 24, 5, 8


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _same(x: list, y: list) -> bool:
    """Equal entry for entry, a NaN equal to a NaN (a run that never settles)."""
    return len(x) == len(y) and all(
        u == v or (isinstance(u, float) and isinstance(v, float) and u != u and v != v)
        for u, v in zip(x, y, strict=True))


def _start(args: list[str], cwd: Path) -> subprocess.Popen:
    cwd.mkdir(parents=True, exist_ok=True)
    return subprocess.Popen([sys.executable, "-m", *args], cwd=cwd,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


@pytest.mark.slow
def test_a_campaign_on_an_external_scheduler_equals_the_local_cluster(tmp_path) -> None:
    from dask.distributed import Client

    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    procs = [_start(["distributed.cli.dask_scheduler", "--host", "127.0.0.1", "--port",
                     str(port), "--no-dashboard"], tmp_path / "scheduler")]
    try:
        time.sleep(1.0)
        for k in (1, 2):
            folder = tmp_path / f"worker{k}"
            procs.append(_start(["distributed.cli.dask_worker", address, "--nworkers", "1",
                                 "--nthreads", "1", "--no-dashboard", "--local-directory",
                                 str(folder), "--name", f"w{k}"], folder))
        with Client(address, timeout="30s") as client:
            client.wait_for_workers(2, timeout=120)
            assert len(client.scheduler_info()["workers"]) == 2
        external = run_campaign(["k2_ampc"], SAMPLES, SEED, tmp_path / "external",
                                scheduler=address, chunk_samples=CHUNK, progress=False)
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in procs:
            p.wait(timeout=30)
    local = run_campaign(["k2_ampc"], SAMPLES, SEED, tmp_path / "local", workers=1,
                         chunk_samples=CHUNK, progress=False)
    a, b = pq.read_table(external.results), pq.read_table(local.results)
    assert a.num_rows == 3 * SAMPLES and a.column_names == b.column_names
    differ = [c for c in a.column_names if not _same(a.column(c).to_pylist(),
                                                     b.column(c).to_pylist())]
    assert differ == []
