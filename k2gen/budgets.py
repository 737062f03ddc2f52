"""The shape of a controller's budget on its ECU target; the numbers are in the catalogue.

Instructions are counted on the emulated Cortex-M (QEMU ``-icount``, deterministic), code
and stack are bytes. Each architecture's entry in :mod:`k2gen.controllers.catalogue` holds
its budgets, and CI enforces every number.
"""

from __future__ import annotations

from dataclasses import dataclass

#: an adaptive MPC's generated step over its hand-written twin, instructions per step, on
#: x86 (make bench) and on its emulated target (make ecu): issue 16
BASELINE_RATIO = 1.2
#: k2_mmpc's step over k2_cmpc's, instructions per step of the same precision on x86 (make
#: bench): the thesis's switch and the ten controllers' slew bounds may cost this much on
#: top of the QP they share (issue 27)
MMPC_OVER_CMPC = 1.065


@dataclass(frozen=True)
class Budget:
    """Limits for one controller on its target (positional: mean, max, code, stack)."""

    mean_instructions_per_step: int
    max_instructions_per_step: int
    code_bytes: int
    stack_bytes: int
