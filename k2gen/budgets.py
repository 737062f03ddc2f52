"""What each generated controller may cost on its ECU target; CI enforces every number.

Instructions are counted on the emulated Cortex-M (QEMU ``-icount``, deterministic), code
and stack are bytes. The budgets sit about 10 % above what the controllers measure today,
so a regression fails CI before it reaches an integrator's task budget.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Budget:
    """Limits for one controller on its target (positional: mean, max, code, stack)."""

    mean_instructions_per_step: int
    max_instructions_per_step: int
    code_bytes: int
    stack_bytes: int


BUDGETS = {
    "k2_ampc": Budget(395, 440, 2700, 190),
    "k2_ampc_f32": Budget(575, 760, 2250, 130),
    "k2_ampc_ug": Budget(385, 400, 2600, 180),
    "k2_ampc_ug_f32": Budget(560, 760, 2150, 130),
    "k2_ampc_kf": Budget(540, 580, 3550, 275),
    "k2_ampc_kf_f32": Budget(900, 1150, 3100, 170),
    "k2_ampc_ff": Budget(525, 580, 3450, 265),
    "k2_ampc_ff_f32": Budget(870, 1150, 3000, 180),
    "k2_cmpc": Budget(45000, 45000, 33000, 2650),
    "k2_cmpc_f32": Budget(99500, 99800, 33800, 1620),
}
