"""Issue 15's targets, measured in one run: a whole k2_cmpc step (Hp = 20) costs at most a
tenth of the instructions of OSQP's generated code solving the same QPs, and no more than
DAQP's exact solve alone, at a first move at least as close to the exact solution.
Instruction counts under callgrind do not depend on load."""

from __future__ import annotations

import numpy as np
import pytest

from tests.conftest import need_tool

pytest.importorskip("osqp")
pytest.importorskip("daqp")

from k2gen.studies.qp_bench import (  # noqa: E402
    cmpc_instructions,
    daqp_instructions,
    exact_first_moves,
    osqp_instructions,
    osqp_tolerance,
    qp_sequence,
)

HP = 20


#: QPs of the 4000-sample step sequence: every 64th (62) in ``make test``, every 16th (250)
#: in ``make check``
EVERY = [64, pytest.param(16, marks=pytest.mark.slow)]


@pytest.mark.parametrize("every", EVERY)
def test_ten_times_fewer_instructions_than_osqp_and_no_more_than_daqp_at_hp20(every) -> None:
    need_tool("valgrind")
    seq = qp_sequence(HP, every=every)  # QPs spread over the whole step sequence
    exact = exact_first_moves(HP, seq)
    eps, osqp_error_ma = osqp_tolerance(HP, seq, exact)
    cmpc_error_ma = np.max(np.abs(np.array([generated for _, generated, _ in seq]) - exact))
    assert cmpc_error_ma <= osqp_error_ma
    osqp = osqp_instructions(HP, seq, eps)
    cmpc, _ = cmpc_instructions(HP, "double")
    assert osqp / cmpc >= 10.0
    assert cmpc <= daqp_instructions(HP, seq)
