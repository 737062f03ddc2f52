"""What each generated controller may cost on its ECU target; CI enforces every number.

Instructions are counted on the emulated Cortex-M (QEMU ``-icount``, deterministic), code
and stack are bytes. The budgets sit about 10 % above what the controllers measure today,
so a regression fails CI before it reaches an integrator's task budget.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Budget:
    """Limits for one controller on its target."""

    mean_instructions_per_step: int
    max_instructions_per_step: int
    code_bytes: int
    stack_bytes: int


BUDGETS = {
    "k2_ampc": Budget(mean_instructions_per_step=440, max_instructions_per_step=500,
                      code_bytes=2800, stack_bytes=260),
    "k2_ampc_f32": Budget(mean_instructions_per_step=580, max_instructions_per_step=800,
                          code_bytes=2300, stack_bytes=180),
}
