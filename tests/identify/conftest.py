"""Bench logs made from the reference plants: the truth that identification must recover."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from k2gen.actuator.model import SINGLE_MODEL, THREE_REGION_MODEL
from k2gen.actuator.plant import Perturbations, Plant
from k2gen.identify.excitation import current_ramp, current_steps, plant_log, random_staircase
from k2gen.identify.logs import write_csv, write_mdf

TS_S = 1e-3
#: the bench: sensor noise and a 12-bit ADC's quantization
BENCH = Perturbations(noise_sigma_bar=0.05, quant_step_bar=0.01, seed=3)
#: the three-region valve behind a 2-sample delay and a 3 ms current lag
DELAYED_TRUTH = replace(THREE_REGION_MODEL, delay_samples=2, lag_s=3e-3)


def excitation(ts_s: float = TS_S) -> np.ndarray:
    return np.concatenate([current_steps(ts_s), random_staircase(ts_s)])


def write_log(path, log) -> None:
    columns = {"t_s": log.t_s, "u_ma": log.u_ma, "p_bar": log.p_bar}
    if path.suffix == ".csv":
        write_csv(path, columns)
    else:
        write_mdf(path, log.t_s, {"u_ma": log.u_ma, "p_bar": log.p_bar})


@pytest.fixture(scope="session")
def bench_logs(tmp_path_factory):
    """Steps (MDF4) and ramp (CSV) logs of the delayed three-region valve, and of the
    thesis's two models without delay."""
    root = tmp_path_factory.mktemp("bench")
    logs = {}
    for name, model in (("delayed", DELAYED_TRUTH), ("three", THREE_REGION_MODEL),
                        ("single", SINGLE_MODEL)):
        steps = plant_log(Plant(model, BENCH), excitation(), f"{name}_steps.mf4")
        ramp = plant_log(Plant(model, replace(BENCH, seed=4)), current_ramp(TS_S),
                         f"{name}_ramp.csv")
        for log in (steps, ramp):
            write_log(root / log.source, log)
        write_log(root / f"{name}_steps.csv", steps)
        logs[name] = (root / steps.source, root / ramp.source)
    return logs
