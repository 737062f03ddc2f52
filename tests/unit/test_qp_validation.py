"""k2_cmpc's generated QP solver matches OSQP and DAQP on recorded and constructed
instances, to 0.01 mA within its steps (issue 15), and its closed loop matches
the closed loop with the exact QP solution."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("osqp")
pytest.importorskip("daqp")

from k2gen.actuator.model import SINGLE_MODEL, THREE_REGION_MODEL  # noqa: E402
from k2gen.studies.qp_validation import (  # noqa: E402
    EXACT_TOLERANCE_MA,
    FIRST_MOVE_TOLERANCE_MA,
    Stepper,
    closed_loop_against_exact,
    edge_instances,
    first_move_errors,
    recorded_instances,
)


def test_first_move_matches_osqp_and_daqp_on_recorded_instances() -> None:
    instances = recorded_instances()
    assert len(instances) >= 1000
    err_daqp, err_osqp, _ = first_move_errors(instances)
    assert err_daqp.max() <= EXACT_TOLERANCE_MA
    assert err_osqp.max() <= FIRST_MOVE_TOLERANCE_MA


def test_edge_cases_slew_ceiling_and_slack() -> None:
    cases = edge_instances()
    for inst in cases.values():
        err, _, _ = first_move_errors([inst])
        assert err[0] <= EXACT_TOLERANCE_MA
    assert cases["slew bound active"][1] == pytest.approx(100.0, abs=1e-3)  # dw_max from rest
    _, _, slack = first_move_errors([cases["ceiling out of reach (slack used)"]])
    assert slack[0] > 0.1
    _, _, slack = first_move_errors([cases["pressure ceiling active"]])
    assert slack[0] >= 0.0


@pytest.mark.parametrize("model", [SINGLE_MODEL, THREE_REGION_MODEL])
@pytest.mark.parametrize("level", [pytest.param(0.25, marks=pytest.mark.slow), 0.5,
                                   pytest.param(0.75, marks=pytest.mark.slow)])
def test_closed_loop_matches_the_exact_qp(model, level: float) -> None:
    gen, exact = closed_loop_against_exact(level, model)
    assert abs(gen.overshoot_pct - exact.overshoot_pct) <= 0.5
    assert abs(gen.rise_ms - exact.rise_ms) <= 2.0
    assert abs(gen.settle_ms - exact.settle_ms) <= 2.0
    assert np.isfinite(gen.settle_ms)


def test_the_stepper_ending_its_steps_early_records_what_all_of_them_give() -> None:
    """As the C, the stepper stops once the iterate says a step changes nothing: the QPs,
    moves and states of a 50 % step of the three-region plant are those of every step run."""
    from dataclasses import replace

    from k2gen.actuator.plant import Plant

    early = Stepper()
    every = Stepper(spec=replace(early.spec, solver=replace(early.spec.solver,
                                                             work_index=None)))
    for stepper in (early, every):
        plant = Plant(THREE_REGION_MODEL)
        for k in range(250):
            u, _ = stepper.step(plant.measure(), 0.0 if k < 10 else 21.0)
            plant.step(u)
    assert np.array_equal(early.x, every.x)
    for (qp_a, move_a, scale_a), (qp_b, move_b, scale_b) in zip(
            early.instances, every.instances, strict=True):
        assert np.array_equal(qp_a, qp_b) and move_a == move_b and scale_a == scale_b
