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
    "k2_ampc": Budget(2940, 3000, 16550, 1080),
    "k2_ampc_f32": Budget(2920, 2950, 14500, 450),
    "k2_ampc_ug": Budget(2950, 3000, 16450, 1080),
    "k2_ampc_ug_f32": Budget(2930, 2950, 14550, 460),
    "k2_ampc_kf": Budget(3110, 3170, 17550, 1180),
    "k2_ampc_kf_f32": Budget(3090, 3130, 15550, 520),
    "k2_ampc_ff": Budget(3100, 3130, 17500, 1180),
    "k2_ampc_ff_f32": Budget(3080, 3090, 15600, 520),
    # the valve bank and 7 dual active-set steps (issue 15): at most 15k on the M4F
    "k2_cmpc": Budget(14100, 14250, 29900, 2390),
    "k2_cmpc_f32": Budget(14200, 14350, 27700, 580),
    # the valve bank in front of the Riccati solve (issue 14)
    "k2_alqr": Budget(4510, 4580, 18200, 1100),
    "k2_alqr_f32": Budget(4470, 4490, 16750, 520),
    # k2_cmpc's QP behind the thesis's switch (issue 14); issue 12 asked at most 60k
    "k2_mmpc": Budget(15200, 15400, 35800, 2780),
    "k2_mmpc_f32": Budget(15150, 15350, 34600, 1540),
}
