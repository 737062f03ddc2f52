"""What each generated controller may cost on its ECU target; CI enforces every number.

Instructions are counted on the emulated Cortex-M (QEMU ``-icount``, deterministic), code
and stack are bytes. The budgets sit about 10 % above what the controllers measure today,
so a regression fails CI before it reaches an integrator's task budget.
"""

from __future__ import annotations

from dataclasses import dataclass

#: an adaptive MPC's generated step over its hand-written twin, instructions per step, on
#: x86 (make bench) and on its emulated target (make ecu): issue 16
BASELINE_RATIO = 1.2


@dataclass(frozen=True)
class Budget:
    """Limits for one controller on its target (positional: mean, max, code, stack)."""

    mean_instructions_per_step: int
    max_instructions_per_step: int
    code_bytes: int
    stack_bytes: int


BUDGETS = {
    # the adaptive MPCs: within 1.2x of their hand-written twins on target (issue 16)
    "k2_ampc": Budget(2230, 2330, 12800, 810),
    "k2_ampc_f32": Budget(2220, 2290, 11150, 370),
    "k2_ampc_ug": Budget(2260, 2330, 12700, 810),
    "k2_ampc_ug_f32": Budget(2230, 2250, 11000, 370),
    "k2_ampc_kf": Budget(2390, 2460, 13500, 870),
    "k2_ampc_kf_f32": Budget(2360, 2380, 11800, 405),
    "k2_ampc_ff": Budget(2380, 2420, 13450, 880),
    "k2_ampc_ff_f32": Budget(2350, 2380, 11750, 405),
    # the valve bank and 7 dual active-set steps (issue 15): at most 15k on the M4F and no
    # stack frame above 512 bytes
    "k2_cmpc": Budget(14100, 14250, 27600, 1450),
    "k2_cmpc_f32": Budget(13450, 13600, 24400, 512),
    # the valve bank in front of the Riccati solve (issue 14)
    "k2_alqr": Budget(3820, 3870, 14250, 860),
    "k2_alqr_f32": Budget(3760, 3790, 13100, 405),
    # k2_cmpc's QP behind the thesis's switch (issue 14); issue 12 asked at most 60k
    "k2_mmpc": Budget(14650, 14830, 31500, 2750),
    "k2_mmpc_f32": Budget(14350, 14520, 29300, 625),
}
