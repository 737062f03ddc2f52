"""The corners under other noise seeds (k2gen.studies.corner_noise, the margin column of
docs/hydraulics.md) and the robustness page's table reader."""

from __future__ import annotations

import subprocess
import sys
from dataclasses import replace

import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from k2gen.campaign.corners import corner_samples, under_seeds
from k2gen.errors import K2GenError
from k2gen.studies import corner_noise, hydraulics_alternatives
from k2gen.studies.robustness_hydraulics import rows_by_controller


def test_a_corner_under_seeds_is_the_same_plant_with_other_noise() -> None:
    c = corner_samples()[5]
    copies = under_seeds(c, [11, 12, 13], first_index=30)
    assert [s.index for s in copies] == [30, 31, 32]
    assert [s.pert.seed for s in copies] == [11, 12, 13]
    assert all(s.base == c.base and s.model == c.model for s in copies)
    assert all(replace(s.pert, seed=c.pert.seed) == c.pert for s in copies)


def test_the_count_starts_with_the_corner_s_own_seed() -> None:
    one = corner_noise.count("k2_ampc", "numpy", 1)
    three = corner_noise.count("k2_ampc", "numpy", 3)
    assert one.runs == 1 and three.runs == 3
    assert one.own_seed_passed == three.own_seed_passed
    assert three.passed <= three.runs


@pytest.mark.parametrize("n", [0, -1, 2.5, True])
def test_a_count_of_no_seeds_is_refused(n) -> None:
    with pytest.raises(K2GenError, match="n_seeds"):
        corner_noise.count("k2_ampc", "numpy", n)


def test_an_unknown_corner_is_refused() -> None:
    with pytest.raises(K2GenError, match="corner"):
        corner_noise.corner(("single", 2, 0.0, 1.0, 1.0))


def test_a_bad_seeds_argument_is_one_line_and_exit_2() -> None:
    done = subprocess.run([sys.executable, "-m", "k2gen.studies.corner_noise", "many"],
                          capture_output=True, text=True, check=False)
    assert done.returncode == 2 and "Traceback" not in done.stderr
    assert len(done.stderr.strip().splitlines()) == 1 and "SEEDS" in done.stderr


def test_the_margin_counts_every_reachable_corner_under_each_seed(monkeypatch) -> None:
    monkeypatch.setattr(hydraulics_alternatives, "MARGIN_SEEDS", 2)
    passed, runs = hydraulics_alternatives.corner_margin("k2_cmpc", {})
    assert 0 < runs <= 2 * len(corner_samples()) and 0 <= passed <= runs


def test_the_table_reader_groups_rows_by_controller(tmp_path) -> None:
    cols = {c: [] for c in ("controller", "reachable", "passed", "stable", "leak_ok",
                            "activity_ok", "passed_all", "du_rms_ma", "rise_ms")}
    for ctrl, du in (("a", 1.0), ("b", 2.0), ("a", 3.0)):
        for k, v in zip(cols, (ctrl, True, True, True, True, True, True, du, 40.0),
                        strict=True):
            cols[k].append(v)
    pq.write_table(pa.table(cols), tmp_path / "r.parquet")
    rows = rows_by_controller(tmp_path / "r.parquet", ("a", "b", "c"))
    assert [r["du_rms_ma"] for r in rows["a"]] == [1.0, 3.0]
    assert len(rows["b"]) == 1 and rows["c"] == [] and "rise_ms" not in rows["a"][0]
