"""The thesis's multi-MPC (chapter 3, docs/requirements.md §5.2): its 11 controllers, the switch.

Each controller is an MPC in the MATLAB MPC Toolbox form (3.6) on one of the three models of
the three-region valve: the moves are increments ``dw`` of the virtual input ``w`` (the
current above the model's dead zone), which gives implicit integral action together with an
output-disturbance estimate, and the dead-zone inverse of that model turns ``w`` into a
current.

How the thesis's text is read (the thesis leaves these open; the project's choices):

- ``dw_min`` is the lower bound on the increment per sample, in mA; the thesis gives no
  upper bound, so increments are bounded above only by the range of ``w``;
- the output bounds are ``0 <= p <= P_max``; the upper one is soft (a slack with a large
  weight, as the MPC Toolbox makes output constraints by default), so a QP is always feasible;
- row 11's w_max is printed as "-0.087": that is its ``dw_min`` slipped into the w_max slot
  (row 11 has no dw_min of its own, and -0.087 is row 4's dw_min). Row 11 is built on model 1,
  so its ``w_max`` is model 1's, 662.91 mA, like rows 1-3;
- every controller estimates the output disturbance ``d`` (the model's error) with a
  first-order filter of gain ``DISTURBANCE_GAIN`` per sample, and keeps predicting its own
  state from the applied current even while inactive (section 3.2.2): a switch then starts
  from a prediction that already matches the measurement, which is what makes it bumpless.

The switch (*defined here*): controller 11 while the reference is at or below
``R_OPEN_BAR``; otherwise the model is chosen by the measured pressure (the three-region
model's bands, 12.5 % and 50 % of P_max, each with a hysteresis of ``P_HYSTERESIS_BAR``), and
within a model by the reference: controllers 1-3 split the reference at 25 % and 50 % of
P_max, controllers 4-9 at 25, 35, 45, 55 and 65 %, each with ``R_HYSTERESIS_BAR``. The larger
the target, the larger the ``|dw_min|`` of the chosen controller, so a high target is reached
with a controller that can also take the current back down quickly.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from k2gen.actuator.model import THREE_REGION_MODEL, FirstOrderRegion, HammersteinModel
from k2gen.errors import K2GenError

P_MAX_BAR = THREE_REGION_MODEL.limits.p_max_bar
U_MAX_MA = THREE_REGION_MODEL.limits.u_max_ma
DISTURBANCE_GAIN = 0.2
R_OPEN_BAR = 0.1
P_HYSTERESIS_BAR = 0.5
R_HYSTERESIS_BAR = 0.25
#: output-constraint slack weight, per bar^2 (the moves' weights are of order 1..15)
SLACK_WEIGHT = 1e6


@dataclass(frozen=True)
class MpcSettings:
    """One controller of the bank (a row of docs/requirements.md §5.2).

    Attributes
    ----------
    number : int
        1..11 as in the thesis.
    model : int
        0, 1, 2: the region of the three-region model it is built on.
    q_p, r : float
        Weights on the pressure error (1/bar^2) and the increment (1/mA^2).
    w_max_ma, dw_min_ma : float
        Largest virtual input, and the lower bound of its increment per sample.
    hp : int
        Prediction and control horizon, samples (Hp = Hc).

    """

    number: int
    model: int
    q_p: float
    r: float
    w_max_ma: float
    dw_min_ma: float
    hp: int

    @property
    def region(self) -> FirstOrderRegion:
        """The model this controller predicts with."""
        return THREE_REGION_MODEL.regions[self.model]


#: the thesis's bank, (3.7)-(3.17)
THESIS_BANK = (
    MpcSettings(1, 0, 0.55, 1.0, 662.91, -0.04, 150),
    MpcSettings(2, 0, 10.0, 12.0, 662.91, -0.075, 150),
    MpcSettings(3, 0, 10.0, 12.0, 662.91, -0.075, 150),
    MpcSettings(4, 1, 10.0, 12.0, 632.31, -0.087, 150),
    MpcSettings(5, 1, 10.0, 11.8, 632.31, -0.1, 150),
    MpcSettings(6, 1, 10.0, 12.5, 632.31, -0.115, 150),
    MpcSettings(7, 1, 10.0, 12.8, 632.31, -0.14, 150),
    MpcSettings(8, 1, 10.0, 15.0, 632.31, -0.14, 150),
    MpcSettings(9, 1, 10.0, 15.0, 632.31, -0.17, 150),
    MpcSettings(10, 2, 0.0415, 6.7281, 578.83, -2.8, 20),
    MpcSettings(11, 0, 0.55, 1.0, 662.91, -0.087, 150),
)



def _retuned(s: MpcSettings) -> MpcSettings:
    if s.number <= 3:
        return replace(s, dw_min_ma=-0.5)
    if s.number <= 9:
        return replace(s, r=2.0 * s.r, dw_min_ma=-20.0)
    if s.number == 10:
        return replace(s, q_p=10.0, r=0.02, dw_min_ma=-20.0)
    return replace(s, dw_min_ma=-50.0)  # 11, the release


#: the bank retuned to meet docs/requirements.md §3 on the three-region plant (docs/mmpc.md):
#: with the thesis's dw_min, the current can come down by only 0.04-0.17 mA per sample, so a
#: controller that hands over above its target's region leaves an overshoot that the next one
#: (controller 10, whose printed weights barely act) cannot take back. Here the medium
#: controllers may come down by 20 mA per sample at twice the move weight, and controller 10
#: tracks with the medium group's pressure weight; the low group's descent is 0.5 mA/sample;
#: controller 11 releases at 50 mA/sample (at 0.087 it takes 7 s to empty the clutch).
RETUNED_BANK = tuple(_retuned(s) for s in THESIS_BANK)

#: reference thresholds within a model's group, fractions of P_max, and the group's members
GROUPS = {
    0: ((0.25, 0.5), (1, 2, 3)),
    1: ((0.25, 0.35, 0.45, 0.55, 0.65), (4, 5, 6, 7, 8, 9)),
    2: ((), (10,)),
}


#: the bank's low, medium and high pressure models
N_MODELS = 3


class Valve:
    """The three models the bank is built on, and the switch's thresholds from them."""

    def __init__(self, model: HammersteinModel) -> None:
        if len(model.regions) != N_MODELS:
            raise K2GenError("k2_mmpc model", "a model with 3 regions (the bank's low, medium "
                             "and high pressure models)", f"{len(model.regions)} region(s)")
        self.model = model
        self.region_bounds_bar = tuple(r.p_upper_bar for r in model.regions[:-1])
        p_max = model.limits.p_max_bar
        self.r_thresholds_bar = tuple(sorted({t * p_max for th, _ in GROUPS.values()
                                              for t in th}))

    def region(self, s: MpcSettings) -> FirstOrderRegion:
        """The model controller ``s`` predicts with."""
        return self.model.regions[s.model]


_THESIS_VALVE = Valve(THREE_REGION_MODEL)
#: the switch's pressure thresholds, bar (one latch each)
REGION_BOUNDS_BAR = _THESIS_VALVE.region_bounds_bar
#: every reference threshold of every group, bar, in increasing order (one latch each)
R_THRESHOLDS_BAR = _THESIS_VALVE.r_thresholds_bar


def latch(value: float, threshold: float, band: float, previous: float) -> float:
    """A hysteretic comparison: 1 above ``threshold + band``, 0 below ``threshold - band``.

    In between it keeps what it was. The band is taken from the value, not added to the
    threshold, as k2_mmpc's generated switch does (``k2gen.controllers.mmpc.latched_count``):
    the two then round alike.

    Examples
    --------
    >>> latch(5.6, 5.25, 0.5, 0.0), latch(5.8, 5.25, 0.5, 0.0), latch(4.8, 5.25, 0.5, 1.0)
    (0.0, 1.0, 1.0)

    """
    if value - band >= threshold:
        return 1.0
    if value + band < threshold:
        return 0.0
    return previous


def group_members(model: int, r_latches: tuple[float, ...]) -> int:
    """The controller of ``model``'s group that the reference latches select."""
    thresholds, members = GROUPS[model]
    index = sum(r_latches[R_THRESHOLDS_BAR.index(t * P_MAX_BAR)] for t in thresholds)
    return members[int(index)]


@dataclass
class SwitchState:
    """What the switch remembers: one latch per pressure and per reference threshold."""

    p_latches: tuple[float, ...] = (0.0,) * len(REGION_BOUNDS_BAR)
    r_latches: tuple[float, ...] = (0.0,) * len(R_THRESHOLDS_BAR)
    active: int = 11
    samples_since_switch: int = 0


def select_controller(state: SwitchState, p_bar: float, r_bar: float) -> int:
    """Update ``state`` for this sample and return the active controller's number (1..11)."""
    state.p_latches = tuple(latch(p_bar, t, P_HYSTERESIS_BAR, old)
                            for t, old in zip(REGION_BOUNDS_BAR, state.p_latches, strict=True))
    state.r_latches = tuple(latch(r_bar, t, R_HYSTERESIS_BAR, old)
                            for t, old in zip(R_THRESHOLDS_BAR, state.r_latches, strict=True))
    model = int(sum(state.p_latches))
    active = 11 if r_bar <= R_OPEN_BAR else group_members(model, state.r_latches)
    state.samples_since_switch = 0 if active != state.active else state.samples_since_switch + 1
    state.active = active
    return active
