"""The QP_INCOMPLETE measurements of docs/cmpc.md: float32 evaluation and the runs again."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from k2gen.errors import K2GenError
from k2gen.native.batch import BatchController
from k2gen.studies.qp_incomplete import (
    UNFLAGGED_TARGET_MA,
    envelope_incomplete,
    float32_function,
    random_instance_stats,
)


def test_a_float32_function_rounds_every_operation_to_float32() -> None:
    x = ca.SX.sym("x", 3)
    fn = ca.Function("f", [x], [ca.vertcat(x[0] * x[1] + x[2], ca.sqrt(x[0]) / 3.0)])
    args = np.array([0.1, 1e8 + 3.0, -1e7], dtype=np.float32)
    out = float32_function(fn, "t_f32")(args)[0]
    a, b, c = args
    expected = np.array([a * b + c, np.sqrt(a) / np.float32(3.0)], dtype=np.float32)
    assert out.dtype == np.float32 and out.tobytes() == expected.tobytes()
    # and not float64's: the product rounds differently
    assert float(out[0]) != 0.1 * (1e8 + 3.0) - 1e7


def test_random_instances_in_float64_meet_their_target_and_fewer_steps_flag() -> None:
    today = random_instance_stats(60)
    assert today.incomplete == 0 and today.worst_unflagged_ma <= UNFLAGGED_TARGET_MA["double"]
    # three steps leave QPs unsolved (the first move may be right already); those not
    # flagged are solved
    few = random_instance_stats(60, n_steps=3)
    assert few.incomplete > 0
    assert few.worst_unflagged_ma <= UNFLAGGED_TARGET_MA["double"]


def test_float32_random_instances_meet_their_target_once_polished() -> None:
    r = random_instance_stats(400, real="float")
    # rounding leaves an error, never exactly DAQP's; the steps' own point is off by more
    # than issue 28's 0.05 mA on about 3 % of these ill-conditioned instances (weights up to
    # 1e10, the QP itself built in float32), the point put back onto its active rows on none
    assert r.n == 400 and 0.0 < r.worst_unflagged_ma <= UNFLAGGED_TARGET_MA["float"]
    assert r.unflagged_over_target == 0


def test_without_the_polish_float32_misses_the_target() -> None:
    r = random_instance_stats(400, real="float", passes=0)
    assert r.unflagged_over_target > 0 and r.passes == 0


def test_flagged_envelope_runs_are_run_again_and_their_moves_measured() -> None:
    # 8 steps (the solver before issue 28) leave enough of these 60 plants' QPs unsolved
    e = envelope_incomplete("hydraulics", n_plants=60, chunk=60, real="float", n_iter=8)
    assert e.runs == 180 and e.runs_incomplete > 0
    assert e.flagged_samples >= e.runs_incomplete and 0.0 < e.worst_flagged_ma < 1000.0
    counted = envelope_incomplete("hydraulics", n_plants=60, chunk=60, real="float",
                                  n_iter=8, errors=False)
    assert counted.runs_incomplete == e.runs_incomplete and counted.flagged_samples is None


def test_solver_work_is_refused_for_a_controller_without_a_solver() -> None:
    with pytest.raises(K2GenError, match="k2_ampc"):
        BatchController("k2_ampc", 1).solver_work(0)
