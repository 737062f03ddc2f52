"""The campaign: results independent of workers and chunking, resume, retries, bad input."""

from __future__ import annotations

import os
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from k2gen.campaign.run import campaign_key, judging_roots, run_campaign, tree_digest
from k2gen.campaign.store import chunk_path
from k2gen.cli import main

N, SEED = 96, 7


def same(a, b) -> bool:
    """Tables equal in every column, NaN equal to NaN (a run that never settled)."""
    import numpy as np

    if a.column_names != b.column_names or a.num_rows != b.num_rows:
        return False
    for name in a.column_names:
        x = a.column(name).to_numpy(zero_copy_only=False)
        y = b.column(name).to_numpy(zero_copy_only=False)
        if not np.array_equal(x, y, equal_nan=x.dtype.kind == "f"):
            return False
    return True


@pytest.fixture(scope="module")
def two_workers(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("two")
    run_campaign(["k2_ampc"], N, SEED, out, workers=2, chunk_samples=32, progress=False)
    return out


def test_one_and_two_workers_and_any_chunking_give_identical_results(two_workers, tmp_path):
    one = tmp_path / "one"
    run_campaign(["k2_ampc"], N, SEED, one, workers=1, chunk_samples=48, progress=False)
    a = pq.read_table(two_workers / "results.parquet")
    b = pq.read_table(one / "results.parquet")
    assert a.num_rows == 3 * N and same(a, b)
    assert set(a.column("level_pct").to_pylist()) == {25, 50, 75}
    assert {"gain_factor", "delay_samples", "overshoot_pct", "passed"} <= set(a.column_names)


def test_the_c_engine_gives_identical_results_for_any_workers_and_chunking(tmp_path):
    a = run_campaign(["k2_ampc"], N, SEED, tmp_path / "two", workers=2, chunk_samples=32,
                     progress=False, engine="c")
    b = run_campaign(["k2_ampc"], N, SEED, tmp_path / "one", workers=1, chunk_samples=48,
                     progress=False, engine="c")
    ta, tb = pq.read_table(a.results), pq.read_table(b.results)
    assert ta.num_rows == 3 * N and same(ta, tb)
    assert "status_bits" in ta.column_names
    assert campaign_key("k2_ampc", N, SEED, 32, engine="c") != campaign_key("k2_ampc", N, SEED, 32)


def test_an_interrupted_campaign_resumes_from_the_chunks_on_disk(two_workers, tmp_path):
    out = tmp_path / "resume"
    out.mkdir()
    key = campaign_key("k2_ampc", N, SEED, 32)
    # a campaign that stopped after two of its three chunks
    for index in (0, 2):
        src = chunk_path(two_workers, "k2_ampc", key, index)
        dst = chunk_path(out, "k2_ampc", key, index)
        dst.parent.mkdir(parents=True, exist_ok=True)
        dst.write_bytes(src.read_bytes())
    stamp = {i: os.stat(chunk_path(out, "k2_ampc", key, i)).st_mtime_ns for i in (0, 2)}
    # and the third damaged since: it is computed again (an ArrowInvalid traceback before)
    chunk_path(out, "k2_ampc", key, 1).write_text("not parquet\n")
    result = run_campaign(["k2_ampc"], N, SEED, out, workers=1, chunk_samples=32,
                          progress=False)
    assert (result.computed_chunks, result.reused_chunks) == (1, 2)
    assert {i: os.stat(chunk_path(out, "k2_ampc", key, i)).st_mtime_ns
            for i in (0, 2)} == stamp
    assert same(pq.read_table(out / "results.parquet"),
                pq.read_table(two_workers / "results.parquet"))


def test_chunks_of_another_seed_or_controller_code_are_not_reused(two_workers, tmp_path):
    out = tmp_path / "other"
    out.mkdir()
    for path in (two_workers / "chunks").iterdir():
        (out / "chunks").mkdir(exist_ok=True)
        (out / "chunks" / path.name).write_bytes(path.read_bytes())
    result = run_campaign(["k2_ampc"], N, SEED + 1, out, workers=1, chunk_samples=32,
                          progress=False)
    assert (result.computed_chunks, result.reused_chunks) == (3, 0)
    # the key follows the generated C and the chunking
    assert campaign_key("k2_ampc", N, SEED, 32) != campaign_key("k2_ampc_ug", N, SEED, 32)
    assert campaign_key("k2_ampc", N, SEED, 32) != campaign_key("k2_ampc", N, SEED, 48)


def test_chunks_of_another_criterion_or_plant_are_not_reused(monkeypatch, tmp_path) -> None:
    from k2gen.campaign import run

    # the code that judges is part of the key: a chunk of yesterday's criterion is not today's
    key = campaign_key("k2_ampc", N, SEED, 32)
    monkeypatch.setattr(run, "judging_code", lambda: b"another criterion")
    assert campaign_key("k2_ampc", N, SEED, 32) != key
    # and that digest follows every file's content and name, not the bytecode caches
    (tmp_path / "sil").mkdir()
    metrics = tmp_path / "sil" / "metrics.py"
    metrics.write_text("SS_WINDOW_S = 0.2\n", encoding="utf-8")
    before = tree_digest((tmp_path / "sil",))
    (tmp_path / "sil" / "__pycache__").mkdir()
    (tmp_path / "sil" / "__pycache__" / "metrics.pyc").write_bytes(b"cache")
    assert tree_digest((tmp_path / "sil",)) == before
    metrics.write_text("SS_WINDOW_S = 0.1\n", encoding="utf-8")
    assert tree_digest((tmp_path / "sil",)) != before
    metrics.rename(tmp_path / "sil" / "verdict.py")
    metrics.with_name("verdict.py").write_text("SS_WINDOW_S = 0.2\n", encoding="utf-8")
    assert tree_digest((tmp_path / "sil",)) != before
    with pytest.raises(FileNotFoundError):
        tree_digest((tmp_path / "no such folder",))
    # the real key covers the criterion, the plants, the defaults and the C batch plant
    covered = [f for root in judging_roots() for f in root.rglob("*")]
    for module in ("sil/metrics.py", "campaign/verdict.py", "actuator/batch_plant.py",
                   "controllers/catalogue.py", "batch/batch_plant.c", "batch/batch_loop.c"):
        assert any(f.as_posix().endswith(module) for f in covered), module


def _dies_once(marker: str) -> int:
    if not os.path.exists(marker):
        Path(marker).write_text("died", encoding="utf-8")
        os._exit(1)  # the worker process dies mid-chunk
    return 42


def test_a_chunk_whose_worker_dies_is_retried(tmp_path) -> None:
    from k2gen.campaign.cluster import dask_client, run_all

    results = []
    with dask_client(None, 2) as client:
        run_all(client, _dies_once, [(str(tmp_path / "marker"),)], results.append)
    assert results == [42]


@pytest.mark.parametrize("argv,expect", [
    (["--controllers", "k2_nope"], "controller"),
    (["--samples", "0"], "--samples"),
    (["--model", "missing.toml"], "--model"),
    (["--scheduler", "tcp://127.0.0.1:9"], "--scheduler"),
])
def test_bad_input_is_one_line_and_exit_2_before_any_work(argv, expect, tmp_path, capsys):
    out = tmp_path / "c"
    assert main(["campaign", "--out", str(out), "--quiet", "--samples", "8", *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and expect in err[0], err
    assert not (out / "results.parquet").exists()


@pytest.mark.parametrize("prefix", ["k2_ampc", "k2_cmpc_f32", "k2_mmpc"])
def test_the_soak_with_hostile_samples_keeps_every_command_safe(prefix: str) -> None:
    from k2gen.campaign.soak import run_soak

    r = run_soak(prefix, 120.0, seed=3, instances=20)
    assert r.samples == 120_000 and r.hostile > 0.008 * r.samples
    assert r.violations == 0 and r.outside_box == 0
    # every hostile measurement and reference was flagged, and nothing else went wrong but
    # a rare QP_INCOMPLETE (bit 9) of the float32 twin: its rounding can leave a row a few
    # 1e-6 over its bound (docs/cmpc.md; 9 of 120,000 samples here), the move still in range
    assert r.status_counts.get(0, 0) + r.status_counts.get(1, 0) == r.hostile
    allowed = {0, 1, 9} if prefix.endswith("_f32") else {0, 1}
    assert set(r.status_counts) <= allowed
    assert r.status_counts.get(9, 0) <= 1e-4 * r.samples


def test_soak_through_the_cli(tmp_path, capsys) -> None:
    import socket
    import warnings

    out = tmp_path / "c"
    taken = socket.socket()
    try:  # Dask's default dashboard port in use, as by another cluster: no warning for it
        taken.bind(("", 8787))
        taken.listen()
    except OSError:
        pass  # in use already
    with taken, warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        assert main(["campaign", "--controllers", "k2_ampc", "--samples", "16", "--workers",
                     "1", "--soak-s", "30", "--quiet", "--out", str(out)]) == 0
    assert not [w for w in caught if "already in use" in str(w.message)]
    summary = (out / "summary.md").read_text()
    assert "## Soak" in summary and "| k2_ampc | 0.01 |" in summary
    assert (out / "k2_ampc_maps.png").stat().st_size > 10_000


def test_a_worst_run_of_the_summary_pastes_into_the_sil(two_workers, tmp_path, capsys) -> None:
    import json
    import re

    from k2gen.campaign.report import summary_markdown

    table = pq.read_table(two_workers / "results.parquet")
    summary = summary_markdown(table)
    worst = re.search(r"\| k2_ampc \| (\d+) \|.*`(\{\"base\".*?\})`", summary)
    level, plant = int(worst.group(1)), worst.group(2)
    seed = json.loads(plant)["pert"]["seed"]
    row = [r for r in table.to_pylist() if r["seed"] == seed and r["level_pct"] == level][0]
    out = tmp_path / "sil"
    # the SIL replays that plant (its first second) and exits with its own verdict: 1, naming
    # the run, exactly when the campaign's run failed
    code = main(["sil", "--controllers", "k2_ampc", "--plant", plant, "--out", str(out)])
    assert code == (0 if row["passed"] else 1)
    if code:
        assert "campaign plant" in capsys.readouterr().err
    report = (out / "k2_ampc" / "report.md").read_text()
    assert report.count("campaign plant |") >= 3  # the three steps, on that plant only
    assert "| k2_ampc | single |" not in report
    assert main(["sil", "--controllers", "k2_ampc", "--plant", '{"base": "x"}',
                 "--out", str(out)]) == 2
    assert main(["sil", "--controllers", "k2_ampc", "--plant",
                 '{"base": "single", "pert": {"gain_factor": 50}}', "--out", str(out)]) == 2
    assert "gain_factor" in capsys.readouterr().err.strip().splitlines()[-1]


def test_a_campaign_over_a_model_file(tmp_path) -> None:
    from dataclasses import replace

    from k2gen.actuator.model import THREE_REGION_MODEL
    from k2gen.actuator.model_file import write_model_file

    valve = replace(THREE_REGION_MODEL, name="campaign-valve", delay_samples=1)
    path = write_model_file(valve, tmp_path / "campaign-valve.toml")
    out = tmp_path / "c"
    result = run_campaign(["k2_ampc", "k2_mmpc"], 12, SEED, out, workers=1,
                          model_path=str(path), progress=False)
    table = pq.read_table(result.results)
    assert table.num_rows == 2 * 3 * 12
    assert set(table.column("base").to_pylist()) == {"campaign-valve"}
    # the controllers were the ones generated for that valve, built beside it
    from k2gen.native.build import BUILD_DIR

    assert list((BUILD_DIR / "model-campaign-valve").glob("generated-build/batch/*/*.so"))
