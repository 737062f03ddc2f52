"""``k2gen campaign --envelope hydraulics``: independent of the chunking, its own chunks, the
verdict columns of docs/requirements.md §8 and §9, and §8's corners."""

from __future__ import annotations

import re

import pyarrow.parquet as pq
import pytest

from k2gen.actuator.envelope import HYDRAULIC_RANGES
from k2gen.campaign.corners import HYDRAULIC_CORNERS, corner_name, hydraulic_corner_samples
from k2gen.campaign.run import campaign_key, run_campaign
from k2gen.cli import main
from tests.campaign.test_campaign import same

N, SEED = 24, 3
COLUMNS = {"passed", "stable", "leak_ok", "activity_ok", "passed_all", "du_rms_ma",
           "du_limit_ma", "hold_p2p_bar", "hold_p2p_limit_bar", "leak_recovery_ms"}


@pytest.mark.slow  # two campaigns on Dask, about 10 s
def test_the_hydraulics_campaign_is_independent_of_the_chunking(tmp_path) -> None:
    a = run_campaign(["k2_ampc"], N, SEED, tmp_path / "a", workers=1, chunk_samples=8,
                     progress=False, envelope="hydraulics")
    b = run_campaign(["k2_ampc"], N, SEED, tmp_path / "b", workers=1, chunk_samples=24,
                     progress=False, envelope="hydraulics")
    ta, tb = pq.read_table(a.results), pq.read_table(b.results)
    assert ta.num_rows == 3 * N and same(ta, tb)
    assert COLUMNS | {name for name, _, _ in HYDRAULIC_RANGES} <= set(ta.column_names)
    cols = ta.to_pydict()
    for row in zip(*(cols[k] for k in ("passed", "stable", "leak_ok", "activity_ok",
                                       "passed_all")), strict=True):
        assert row[-1] == all(row[:-1])
    # its chunks are not the standard envelope's
    assert (campaign_key("k2_ampc", N, SEED, 8, envelope="hydraulics")
            != campaign_key("k2_ampc", N, SEED, 8))


@pytest.mark.slow  # a campaign on Dask and a SIL run, about 10 s
def test_the_cli_offers_the_envelopes_and_the_summary_pastes_into_the_sil(tmp_path, capsys):
    out = tmp_path / "c"
    assert main(["campaign", "--controllers", "k2_ampc", "--samples", "8", "--workers", "1",
                 "--envelope", "hydraulics", "--quiet", "--out", str(out)]) == 0
    summary = (out / "summary.md").read_text()
    assert "envelope hydraulics" in summary and "quiet %" in summary
    plant = re.search(r"`(\{\"base\".*?\})`", summary).group(1)
    assert "line_freq_hz" in plant
    capsys.readouterr()
    # the worst run replayed: the SIL gives its own verdict, exit 1 naming the run if it fails
    code = main(["sil", "--controllers", "k2_ampc", "--plant", plant, "--out",
                 str(tmp_path / "sil")])
    err = capsys.readouterr().err
    assert code in (0, 1) and (code == 0) == ("fail the verdict" not in err)
    assert (tmp_path / "sil" / "summary.md").is_file()
    # a wrong envelope: one line naming the choices, exit 2
    assert main(["campaign", "--envelope", "hydraulic", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "hydraulics" in err


def test_the_hydraulic_corners_are_one_effect_each_at_each_end() -> None:
    corners = hydraulic_corner_samples()
    assert len(corners) == 2 * len(HYDRAULIC_CORNERS) * 2 * 2
    names = {corner_name(c) for c in corners}
    assert names == {name for name, _ in HYDRAULIC_CORNERS}
    keys = {(c.base, corner_name(c), c.pert.delay_samples, c.pert.current_lag_s)
            for c in corners}
    assert len(keys) == len(corners)
    for c in corners:  # one effect on, and nothing of §7 but delay, lag and noise
        assert c.pert.hydraulics and c.pert.gain_factor == 1.0
        assert c.pert.noise_sigma_bar == 0.05
