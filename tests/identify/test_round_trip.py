"""Identify -> codegen -> SIL on the identified plant: docs/requirements.md §3 met; runs as MDF4."""

from __future__ import annotations

import numpy as np
import pytest

from k2gen.actuator.model_file import write_model_file
from k2gen.identify.fit import IdentifySettings, identify
from k2gen.identify.logs import read_log
from k2gen.sil.scenarios import step
from k2gen.sil.suite import generated_for_model, run_sil_suite

#: the model's regions: given bands in ``make test``; in ``make check`` also the automatic
#: search over region boundaries (minutes on 2 cores)
SETTINGS = [pytest.param(IdentifySettings(bands=(5.25, 21.0), name="bench-valve"), id="bands"),
            pytest.param(IdentifySettings(regions=3, name="bench-valve"), id="regions",
                         marks=pytest.mark.slow)]


@pytest.fixture(scope="module", params=SETTINGS)
def round_trip(request, bench_logs, tmp_path_factory):
    steps, _ = bench_logs["three"]
    model = identify(read_log(steps), request.param)
    path = write_model_file(model, tmp_path_factory.mktemp("model") / "bench-valve.toml")
    generated, plants = generated_for_model(path, ["k2_ampc"])
    mdf = tmp_path_factory.mktemp("mdf")
    result = run_sil_suite("k2_ampc", scenarios=[step(f, model.limits) for f in
                                                 (0.25, 0.5, 0.75)],
                           plant_cases=plants[:1], generated=generated, mdf_dir=mdf)
    return model, result, generated


def test_identified_plant_meets_the_requirements(round_trip) -> None:
    model, result, _ = round_trip
    assert all(result.bit_exact.values())
    assert len(result.step_rows) == 3
    for row in result.step_rows:
        m = row.metrics
        assert row.plant == "bench-valve"
        assert m.overshoot_pct <= 10.0
        assert m.rise_ms <= 120.0
        assert m.settle_ms <= 120.0
        assert abs(m.ess_pct_pmax) <= 0.1


def test_sil_runs_are_mdf4_with_the_a2l_measurement_names(round_trip) -> None:
    import re

    from asammdf import MDF

    _, result, generated = round_trip
    assert len(result.mdf_files) == 3
    a2l = (generated.directory / "k2_ampc" / "k2_ampc.a2l").read_text()
    measurements = set(re.findall(r"/begin MEASUREMENT (\S+)", a2l))
    assert "k2_ampc_out_inst.u" in measurements and len(measurements) >= 6
    with MDF(str(result.mdf_files[0])) as mdf:
        names = set(mdf.channels_db)
        u = mdf.get("k2_ampc_out_inst.u")
        assert u.unit == "mA" and len(u.samples) == len(mdf.get("p_ref_bar").samples) > 500
        assert float(u.samples.max()) <= 1000.0
        # each status bit's channel is that bit of the status word
        status = mdf.get("k2_ampc_out_inst.status").samples.astype(np.uint32)
        for bit, name in ((0, "MEAS_REJECTED"), (1, "REF_CLAMPED")):
            channel = mdf.get(f"k2_ampc_out_inst.status.{name}").samples
            assert np.array_equal(channel, (status >> bit) & 1)
    assert measurements | {"p_meas_bar", "p_ref_bar", "p_bar"} <= names
