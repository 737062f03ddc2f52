"""The soak: hours of simulated operation with 1 % hostile samples, in the batch engine.

The operation is spread over ``instances`` plants of the envelope run side by side, each for
``soak_s / instances``: references are the scenario shapes of docs/requirements.md §4 in a random
order, the sensor has the plant's noise, and one sample in a hundred is replaced by a hostile
one (NaN, +-Inf, or out of range, in the measurement or the reference).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from k2gen.actuator.batch_plant import BatchPlant
from k2gen.actuator.envelope import sample_envelope
from k2gen.errors import K2GenError
from k2gen.native.batch import BatchController
from k2gen.sil.scenarios import fast_ramp, ramp, stairs, step

HOSTILE_SHARE = 0.01
HOSTILE_VALUES = (np.nan, np.inf, -np.inf, -50.0, 500.0)
#: state entries that are estimates with a projection box: (entry, lower field, upper field);
#: a lower field written "-name" is the negative of that field
BOXES = (("pole_offset", "-pole_offset_max", "pole_offset_max"),
         ("gain_factor", "gain_factor_min", "gain_factor_max"))


@dataclass
class SoakResult:
    """What a soak saw: samples, violations, estimates outside their box, status bits."""

    prefix: str
    simulated_s: float
    samples: int
    hostile: int
    violations: int
    outside_box: int
    status_counts: dict[int, int] = field(default_factory=dict)


def _references(n: int, limits, rng: np.random.Generator) -> np.ndarray:
    shapes = [step(f, limits).r_bar for f in (0.25, 0.5, 0.75)]
    shapes += [ramp(limits).r_bar, stairs(limits).r_bar, fast_ramp(limits).r_bar]
    out = []
    total = 0
    while total < n:
        shape = shapes[int(rng.integers(len(shapes)))]
        out.append(shape)
        total += len(shape)
    return np.concatenate(out)[:n]


def run_soak(prefix: str, soak_s: float, seed: int = 1, instances: int = 60) -> SoakResult:
    """``soak_s`` of simulated operation of ``prefix``, spread over ``instances`` plants.

    Raises
    ------
    K2GenError
        When ``soak_s`` is not positive or ``instances`` not a positive integer.

    """
    if not (np.isfinite(soak_s) and soak_s > 0.0):
        raise K2GenError("--soak-s", "a duration > 0 s", soak_s)
    if isinstance(instances, bool) or not isinstance(instances, int) or instances <= 0:
        raise K2GenError("instances", "an integer > 0", instances)
    samples = sample_envelope(instances, seed)
    ctrl = BatchController(prefix, instances)
    limits = ctrl.spec.limits
    plant = BatchPlant([(s.model, s.pert) for s in samples])
    n = max(1, int(round(soak_s / instances / limits.ts_s)))
    rng = np.random.default_rng(seed)
    refs = np.stack([_references(n, limits, rng) for _ in range(instances)], axis=1)
    hostile_meas = rng.random((n, instances)) < HOSTILE_SHARE / 2
    hostile_ref = rng.random((n, instances)) < HOSTILE_SHARE / 2
    picks = rng.integers(len(HOSTILE_VALUES), size=(2, n, instances))
    values = np.asarray(HOSTILE_VALUES)
    names = [s.name for s in ctrl.spec.state]
    boxes = [(names.index(e), lo, hi) for e, lo, hi in BOXES if e in names]
    cal = ctrl.calibrations[0]
    # the bounds as the C compares them: in the controller's own real type
    real = np.float32 if ctrl.spec.real == "float" else float
    result = SoakResult(prefix, n * instances * limits.ts_s, n * instances,
                        int(hostile_meas.sum() + hostile_ref.sum()), 0, 0)
    counts = np.zeros(32, dtype=np.int64)
    bits = np.arange(32, dtype=np.uint32)
    for k in range(n):
        p_meas = np.where(hostile_meas[k], values[picks[0, k]], plant.measure())
        r = np.where(hostile_ref[k], values[picks[1, k]], refs[k])
        u, status = ctrl.step(p_meas, r)
        bad = ~np.isfinite(u) | (u < 0.0) | (u > limits.u_max_ma)
        result.violations += int(bad.sum())
        counts += ((status[:, None] >> bits) & 1).sum(axis=0, dtype=np.int64)
        if boxes and k % 50 == 0:
            x = ctrl.states_array()
            for index, lo, hi in boxes:
                low = -real(cal[lo[1:]]) if lo.startswith("-") else real(cal[lo])
                outside = (x[:, index] < low) | (x[:, index] > real(cal[hi]))
                result.outside_box += int(np.sum(outside))
        plant.step(np.where(bad, 0.0, u))
    result.status_counts = {bit: int(c) for bit, c in enumerate(counts) if c}
    return result


def soak_markdown(results: list[SoakResult]) -> str:
    """The soak's table."""
    lines = ["## Soak", "",
             f"Simulated operation with {HOSTILE_SHARE:.0%} hostile samples (NaN, +-Inf, "
             "out-of-range measurement or reference), spread over envelope plants run side by "
             "side. A violation is a command outside [0, U_max] or not finite.", "",
             "| controller | simulated h | samples | hostile | violations | estimates outside "
             "their box | status bit counts |", "|---|---|---|---|---|---|---|"]
    for r in results:
        bits = ", ".join(f"bit {b}: {c}" for b, c in sorted(r.status_counts.items()))
        lines.append(f"| {r.prefix} | {r.simulated_s / 3600:.2f} | {r.samples} | {r.hostile} "
                     f"| {r.violations} | {r.outside_box} | {bits} |")
    return "\n".join(lines) + "\n"
