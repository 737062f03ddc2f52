"""Issues 15 and 28, measured in one run at Hp = 20: a k2_cmpc step costs at most a tenth of
the instructions of OSQP's generated code solving the same QPs, at a first move at least as
close to the exact solution, and on average no more than a step built on DAQP warm-started
in one workspace (k2_cmpc's own front end and condensing plus the solve); its bound (every
dual step run) is at least every step measured. Instruction counts under callgrind do not
depend on load."""

from __future__ import annotations

import numpy as np
import pytest

from tests.conftest import need_tool

pytest.importorskip("osqp")
pytest.importorskip("daqp")

from k2gen.studies.qp_bench import (  # noqa: E402
    cmpc_instructions,
    daqp_warm,
    exact_first_moves,
    front_end_instructions,
    osqp_instructions,
    osqp_tolerance,
    qp_sequence,
)

HP = 20


#: QPs of the 4000-sample step sequence: every 16th (251), in ``make check`` only. The
#: test costs about a minute whatever the sampling (the callgrind runs of k2_cmpc's whole
#: closed loop, its bound and the front end alone), too much of ``make test``'s 5 minutes
EVERY = [pytest.param(16, marks=pytest.mark.slow)]


@pytest.mark.parametrize("every", EVERY)
def test_cheaper_than_osqp_and_than_a_step_on_warm_daqp_at_hp20(every) -> None:
    need_tool("valgrind")
    seq = qp_sequence(HP, every=every)  # QPs spread over the whole step sequence
    exact = exact_first_moves(HP, seq)
    eps, osqp_error_ma = osqp_tolerance(HP, seq, exact)
    cmpc_error_ma = np.max(np.abs(np.array([generated for _, generated, _ in seq]) - exact))
    assert cmpc_error_ma <= osqp_error_ma
    cmpc = cmpc_instructions(HP, "double")
    assert osqp_instructions(HP, seq, eps).mean / cmpc.steps.mean >= 10.0
    warm = daqp_warm(HP, seq)
    assert np.max(np.abs(warm.first_moves - exact)) <= 1e-6
    daqp_step_mean = front_end_instructions(HP) + warm.instructions.mean
    assert cmpc.steps.mean <= daqp_step_mean
    assert cmpc.steps.max <= cmpc.bound
