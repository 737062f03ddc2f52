"""A batch of generated controllers equals B single instances, bit for bit."""

from __future__ import annotations

import numpy as np
import pytest

from k2gen.actuator.batch_plant import BatchPlant
from k2gen.actuator.envelope import sample_envelope
from k2gen.native.batch import BatchController
from k2gen.native.ffi import CController


@pytest.mark.parametrize("prefix", ["k2_ampc", "k2_ampc_f32", "k2_cmpc", "k2_alqr_f32",
                                    "k2_mmpc"])
def test_batch_equals_single_instances_bit_for_bit(prefix: str) -> None:
    samples = sample_envelope(6, seed=3)
    # each instance its own calibration: here the clutch-open threshold differs
    calibrations = [{"r_open_bar": 0.05 * i} for i in range(len(samples))]
    batch = BatchController(prefix, calibrations)
    plant = BatchPlant([(s.model, s.pert) for s in samples])
    n = 1200
    r = np.where(np.arange(n) < 600, 0.5, 0.25) * 42.0
    meas, commands, statuses = [], [], []
    for k in range(n):
        p = plant.measure()
        u, status = batch.step(p, np.full(len(samples), r[k]))
        meas.append(p.copy())
        commands.append(u.copy())
        statuses.append(status.copy())
        plant.step(u)
    meas, commands, statuses = np.array(meas), np.array(commands), np.array(statuses)
    for i, cal in enumerate(calibrations):
        single = CController(prefix, cal)
        single.reset()
        got = np.array([single.step(float(pm), float(rk)) for pm, rk in
                        zip(meas[:, i], r, strict=True)])
        assert got[:, 0].astype(commands.dtype).tobytes() == commands[:, i].tobytes()
        assert got[:, 1].astype(np.uint32).tobytes() == statuses[:, i].tobytes()
    assert np.max(commands) > 500.0


def test_a_bad_calibration_is_refused_before_the_batch_runs() -> None:
    from k2gen.errors import K2GenError

    with pytest.raises(K2GenError, match="gamma"):
        BatchController("k2_ampc", [{}, {"gamma": 5.0}])
