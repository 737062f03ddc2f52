"""Which valve is this? A bank of base models x transport delays x current lags.

A real valve is never the identified model (docs/requirements.md §7): a driver latency and an oil
line delay the command by a few samples, the solenoid current lags it, and the pressure may
follow the single model or the three-region one. A law that assumes none of this overshoots
or cycles as soon as the delay reaches two samples. The bank keeps one hypothesis
``h = (base b, delay d, lag l)`` per combination and, every sample, the one-step prediction
of each,

    i_h(k) = c_l i_h(k-1) + (1 - c_l) u(k-1-d)          the current that acted (mA)
    p_h(k) = a_b p(k-1) + g_b max(i_h(k) - z_b, 0) + bias

with the pole ``a_b``, gain ``g_b`` and dead zone ``z_b`` of base ``b`` at ``p(k-1)``, the
regions blended linearly over ``blend_width_bar`` around each boundary (:func:`scheduled`):
a real valve changes its gain smoothly, and a sharp switch in the model makes the law cycle
at a boundary. Each hypothesis keeps its filtered squared error
``J_h(k) = rho J_h(k-1) + (p(k) - p_h(k))^2``. The hypothesis in use changes only when
another explains the recent samples clearly better (``J < switch_ratio * J_in_use``): in
steady state every hypothesis predicts the same and noise alone cannot make it flip. The
first hypothesis in use is the most cautious one (the last base, the longest delay and lag).

The pressure the law starts from is an estimate, ``p_hat = p_h(k) + meas_gain (p(k) -
p_h(k))`` with ``p_h`` the prediction of the hypothesis in use from the previous estimate:
``meas_gain`` 1 (the default) is the measurement itself; below 1 the sensor's noise reaches
the law attenuated, at the price of trusting the model (docs/hydraulics.md measures both).
The estimate is also the next sample's starting point of every hypothesis's prediction and
of the estimator's regressor; the errors, the estimator's target and the bias see the
measurement against those predictions.

:func:`predict` then runs the selected hypothesis through its delay: from the estimated
pressure, the moves still on their way give the pressure and the acting current at the
time the next move starts to act (a Smith predictor on the hypothesis that fits).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from k2gen.symbolic.logic import both, clamp, select

#: transport delays the bank tells apart, in samples (docs/requirements.md §7: 0 to 3)
DELAYS = (0, 1, 2, 3)
#: the boundary of a region padded onto a base with fewer regions, bar: never reached
UNREACHED_BAR = 1e6
#: errors are compared as ``J + floor``: (0.01 bar)^2, a quarter of a 12-bit ADC step
ERROR_FLOOR_BAR2 = 1e-4


@dataclass(frozen=True)
class Region:
    """One region of a base model; ``p_upper_bar`` is None for the last one."""

    u_dz_ma: ca.SX
    pole: ca.SX
    gain_bar_per_ma: ca.SX
    p_upper_bar: ca.SX | None


@dataclass(frozen=True)
class Local:
    """Pole, gain (bar/mA) and dead zone (mA) of a base at one pressure."""

    pole: ca.SX
    gain: ca.SX
    u_dz: ca.SX


#: a reference gain below this (bar/mA) is taken as this in :func:`gain_share`: no valve has
#: so little gain, and the division never sees a zero (an ECU may trap on one)
GAIN_REF_FLOOR = 1e-12


def gain_share(gain: ca.SX, gain_ref: ca.SX) -> ca.SX:
    """``min(1, gain / gain_ref)``: how much of a reference gain (bar/mA) the valve has.

    A law slows by this share where the valve's gain is small: sensor noise reaches its
    current as ``1 / gain``. ``gain_ref`` 0 gives 1 at every gain. ``gain`` is positive
    (the estimator's box).
    """
    ratio = ca.fmin(gain / ca.fmax(gain_ref, GAIN_REF_FLOOR), 1.0)
    return select(gain_ref > 0.0, ratio, 1.0)


def scheduled(regions: tuple[Region, ...], p_bar: ca.SX, inv_blend: ca.SX) -> Local:
    """The base's pole, gain and dead zone at ``p_bar``, blended across each boundary.

    Across the boundary between two regions the share of the upper one rises linearly
    from 0 to 1 over the blend width (``inv_blend`` is its inverse), centred on the
    boundary, as in :func:`k2gen.actuator.plant.blended`.
    """
    first = regions[0]
    pole, gain, dz = first.pole, first.gain_bar_per_ma, first.u_dz_ma
    for lower, upper in zip(regions[:-1], regions[1:], strict=True):
        share = clamp((p_bar - lower.p_upper_bar) * inv_blend + 0.5, 0.0, 1.0)
        pole = pole + share * (upper.pole - lower.pole)
        gain = gain + share * (upper.gain_bar_per_ma - lower.gain_bar_per_ma)
        dz = dz + share * (upper.u_dz_ma - lower.u_dz_ma)
    return Local(pole, gain, dz)


@dataclass(frozen=True)
class Hypotheses:
    """The bank's layout: ``n_bases x len(delays) x n_lags``, base slowest.

    ``delays`` are :data:`DELAYS` on top of the delay the model file already has.
    """

    n_bases: int
    n_lags: int
    delays: tuple[int, ...] = DELAYS

    @property
    def n(self) -> int:
        """Number of hypotheses."""
        return self.n_bases * len(self.delays) * self.n_lags

    @property
    def n_currents(self) -> int:
        """Number of acting-current states: one per (delay, lag)."""
        return len(self.delays) * self.n_lags

    @property
    def n_past(self) -> int:
        """Length of the delay line: the longest delay, plus the move just sent."""
        return max(self.delays) + 1

    def split(self, h: int) -> tuple[int, int, int]:
        """(base, delay index, lag index) of hypothesis ``h``.

        A base's hypotheses are its (delay, lag) pairs in the order of the currents, so
        hypothesis ``h`` acts through current ``h % n_currents``.
        """
        return h // self.n_currents, (h % self.n_currents) // self.n_lags, h % self.n_lags


@dataclass(frozen=True)
class BankState:
    """The bank's state entries."""

    u_past: list[ca.SX]     # u(k-1) .. u(k-1-longest delay), mA
    currents: list[ca.SX]   # acting current per (delay, lag), mA
    errors: list[ca.SX]     # filtered squared error per hypothesis, bar^2
    selected: ca.SX         # index of the hypothesis in use


@dataclass(frozen=True)
class Model:
    """The first-order model the bank and the laws share: bases, correction, bias."""

    bases: tuple[tuple[Region, ...], ...]
    inv_blend: ca.SX
    lag_poles: list[ca.SX]
    pole_offset: ca.SX
    gain_factor: ca.SX
    bias_bar: ca.SX

    def local(self, base: int, p_bar: ca.SX) -> Local:
        """Base ``base`` at ``p_bar``, with the estimator's correction applied."""
        return self._corrected(scheduled(self.bases[base], p_bar, self.inv_blend))

    def _corrected(self, raw: Local) -> Local:
        return Local(raw.pole + self.pole_offset, raw.gain * self.gain_factor, raw.u_dz)

    def local_of(self, hypothesis: Which, p_bar: ca.SX) -> Local:
        """The base of ``hypothesis`` at ``p_bar``.

        The selected base's region table is picked first, then blended once: a base with
        fewer regions repeats its last one, above a boundary no pressure reaches.
        """
        if len(self.bases) == 1:
            return self.local(0, p_bar)
        n = max(len(b) for b in self.bases)

        def field(j: int, name: str) -> ca.SX:
            # a padded region is the base's last one, whose upper bound is None
            values = [getattr(regions[min(j, len(regions) - 1)], name) for regions in self.bases]
            return hypothesis.of_base([UNREACHED_BAR if v is None else v for v in values])

        table = tuple(Region(field(j, "u_dz_ma"), field(j, "pole"), field(j, "gain_bar_per_ma"),
                             field(j, "p_upper_bar") if j < n - 1 else None)
                      for j in range(n))
        return self._corrected(scheduled(table, p_bar, self.inv_blend))

    def step(self, loc: Local, p_bar: ca.SX, current_ma: ca.SX) -> ca.SX:
        """One sample of the model: ``a p + g max(i - z, 0) + bias``."""
        return loc.pole * p_bar + loc.gain * ca.fmax(current_ma - loc.u_dz, 0.0) + self.bias_bar


def by_thresholds(passed: list[ca.SX], values: list[ca.SX]) -> ca.SX:
    """``values[k]`` for the number ``k`` of ascending thresholds ``passed`` (0/1 tests).

    A chain of selections: ``len(passed)`` of them, and a value that is not selected never
    reaches the result (a NaN in it included).
    """
    out = values[0]
    for flag, v in zip(passed, values[1:], strict=True):
        out = select(flag, v, out)
    return out


@dataclass(frozen=True)
class Which:
    """A hypothesis by the thresholds its index has passed (ascending 0/1 tests).

    ``base_from``: the first hypothesis of each base after the first; ``delay_from``: the
    first of each delay within the base; ``lag_from``: each lag within the delay.
    """

    base_from: list[ca.SX]
    delay_from: list[ca.SX]
    lag_from: list[ca.SX]

    def of_base(self, values: list[ca.SX]) -> ca.SX:
        """The entry of ``values`` (one per base) for this hypothesis's base."""
        return by_thresholds(self.base_from, values)

    def of_lag(self, values: list[ca.SX]) -> ca.SX:
        """The entry of ``values`` (one per lag) for this hypothesis's lag."""
        return by_thresholds(self.lag_from, values)

    def of_current(self, values: list[ca.SX]) -> ca.SX:
        """The entry of ``values`` (one per (delay, lag), delay slowest) for this one."""
        n_lags = len(self.lag_from) + 1
        per_delay = [self.of_lag(values[d * n_lags:(d + 1) * n_lags])
                     for d in range(len(self.delay_from) + 1)]
        return by_thresholds(self.delay_from, per_delay)

    def of_hypothesis(self, values: list[ca.SX]) -> ca.SX:
        """The entry of ``values`` (one per hypothesis) for this one."""
        n = len(values) // (len(self.base_from) + 1)
        return self.of_base([self.of_current(values[b * n:(b + 1) * n])
                             for b in range(len(self.base_from) + 1)])


def which(index: ca.SX, layout: Hypotheses) -> Which:
    """Hypothesis ``index`` (``base * n_currents + delay * n_lags + lag``) by thresholds.

    Comparisons with the first hypothesis of each base, then with the first of each delay
    within the base, then with each lag; the remainders are small whole numbers, computed
    exactly. ``n_bases - 1 + n_delays - 1 + n_lags - 1`` comparisons, and a pick among
    ``n`` values is ``n - 1`` selections: no test per hypothesis, no one-hot sums.
    """
    base_from = [index >= float(b * layout.n_currents) for b in range(1, layout.n_bases)]
    within = index - layout.n_currents * sum(base_from, ca.SX(0.0))
    delay_from = [within >= float(d * layout.n_lags) for d in range(1, len(layout.delays))]
    lag_index = within - layout.n_lags * sum(delay_from, ca.SX(0.0))
    return Which(base_from, delay_from,
                 [lag_index >= float(li) for li in range(1, layout.n_lags)])


@dataclass(frozen=True)
class Selection:
    """What the bank's update found this sample."""

    state: BankState
    now: Which                     # the hypothesis now in use,
    lag_pole: ca.SX                # its lag pole
    acting_ma: ca.SX               # and the current acting now under it
    p_used: ca.SX                  # the pressure estimate (the observation at meas_gain 1)
    p_observed: ca.SX              # the measurement, or the prediction when rejected
    valid: ca.SX                   # 1 when the errors are measured ones
    error_bar: ca.SX               # one-step error of the hypothesis in use for this sample,
    used_prev: Local               # its base at p(k-1)
    used_acting_ma: ca.SX          # and its acting current: what the estimator learns from
    base_changed: ca.SX            # 1 when the hypothesis now in use has another base


def update(layout: Hypotheses, st: BankState, model: Model, p_meas_bar: ca.SX,
           meas_ok: ca.SX, p_prev_bar: ca.SX, prev_valid: ca.SX, rho: ca.SX,
           switch_ratio: ca.SX, meas_gain: ca.SX, nominal_others: ca.SX) -> Selection:
    """One sample of the bank: acting currents, errors, the hypothesis in use.

    The pressure estimate (:attr:`Selection.p_used`) takes ``meas_gain`` of the hypothesis
    in use's one-step error (1: the measurement). A rejected measurement (``meas_ok`` 0) is
    replaced by the prediction of the hypothesis in use; errors are filtered only when this
    and the previous pressure were measured (``prev_valid``), otherwise they and the
    hypothesis in use are left alone.
    """
    currents = []
    for d, delay in enumerate(layout.delays):
        for li, c in enumerate(model.lag_poles):
            i_old = st.currents[d * layout.n_lags + li]
            currents.append(c * i_old + (1.0 - c) * st.u_past[delay])
    prev = [model.local(b, p_prev_bar) for b in range(layout.n_bases)]
    # the hypothesis in use for this sample: its prediction replaces a rejected measurement,
    # and the estimator learns from its error
    in_use = which(st.selected, layout)
    judged = _judged_bases(layout, model, in_use, prev, p_prev_bar, nominal_others)
    predicted = [model.step(judged[h // layout.n_currents], p_prev_bar,
                            currents[h % layout.n_currents]) for h in range(layout.n)]
    used_prev = Local(*(in_use.of_base([getattr(q, f) for q in prev])
                        for f in ("pole", "gain", "u_dz")))
    used_acting = in_use.of_current(currents)
    used_predicted = model.step(used_prev, p_prev_bar, used_acting)
    p_observed = select(meas_ok, p_meas_bar, used_predicted)
    innovation = p_observed - used_predicted
    # written from the observation so that a gain of 1 gives the measurement exactly
    p_used = p_observed - (1.0 - meas_gain) * innovation
    valid = both(meas_ok, prev_valid)
    errors = [p_observed - q for q in predicted]
    # filtered only when valid: then rho j + e^2, else 1 j + 0 (exactly j), one select
    # for all the hypotheses instead of one each
    memory = select(valid, rho, 1.0)
    masked = [valid * e for e in errors]
    new_j = [memory * j + e * e for j, e in zip(st.errors, masked, strict=True)]
    # the best: the first of equals (hypotheses that predict alike, a constant current
    # through every delay and lag, stay with the lower index); one test per hypothesis
    # picks both the index and the error
    best_j, best = new_j[0], ca.SX(0.0)
    for h in range(1, layout.n):
        better = new_j[h] < best_j
        best = select(better, float(h), best)
        best_j = select(better, new_j[h], best_j)
    j_in_use = in_use.of_hypothesis(new_j)
    # errors far below the sensor's resolution say nothing: without the floor, on a
    # noise-free valve the errors all decay to zero and rounding would pick the hypothesis
    clearly_better = best_j + ERROR_FLOOR_BAR2 < switch_ratio * (j_in_use + ERROR_FLOOR_BAR2)
    selected = select(clearly_better, best, st.selected)
    now = which(selected, layout)
    base_changed = _other_base(in_use, now)
    return Selection(
        state=BankState(st.u_past, currents, new_j, selected),
        now=now, lag_pole=now.of_lag(model.lag_poles), acting_ma=now.of_current(currents),
        p_used=p_used, p_observed=p_observed, valid=valid,
        error_bar=innovation, used_prev=used_prev, used_acting_ma=used_acting,
        base_changed=base_changed)


def _other_base(a: Which, b: Which) -> ca.SX:
    """1 when the hypotheses ``a`` and ``b`` have different bases."""
    out = ca.SX(0.0)
    for fa, fb in zip(a.base_from, b.base_from, strict=True):
        out = ca.fmax(out, ca.fabs(fa - fb))
    return out


def _judged_bases(layout: Hypotheses, model: Model, in_use: Which, corrected: list[Local],
                  p_bar: ca.SX, nominal_others: ca.SX) -> list[Local]:
    """Each base as its hypotheses are judged: the one in use with the correction.

    The estimator's correction is learnt on the base in use, so it makes that base fit
    better and any other worse: judged with it, a base chosen wrongly (in the fill, say)
    would keep itself. ``nominal_others`` 1 judges every other base as identified.
    """
    if layout.n_bases == 1:
        return corrected
    out = []
    for b, cor in enumerate(corrected):
        nom = scheduled(model.bases[b], p_bar, model.inv_blend)
        above = in_use.base_from[b - 1] if b > 0 else ca.SX(1.0)
        below = 1.0 - in_use.base_from[b] if b < layout.n_bases - 1 else ca.SX(1.0)
        other = nominal_others * (1.0 - above * below)
        out.append(Local(cor.pole + other * (nom.pole - cor.pole),
                         cor.gain + other * (nom.gain - cor.gain), cor.u_dz))
    return out


@dataclass(frozen=True)
class Prediction:
    """The selected hypothesis run through its delay."""

    p_bar: ca.SX       # pressure when the next move starts to act
    current_ma: ca.SX  # acting current then
    local: Local       # the selected base at that pressure
    hypothesis: Which  # the hypothesis in use (its base, delay and lag)


def predict(layout: Hypotheses, sel: Selection, model: Model, p_bar: ca.SX) -> Prediction:
    """From ``p_bar`` now, the moves still on their way (``u(k-d) .. u(k-1)``)."""
    p, i = p_bar, sel.acting_ma
    c = sel.lag_pole
    delay_from = sel.now.delay_from
    for s in range(max(layout.delays)):
        # the move sent at k - d + s, for the delay d in use; none when d <= s, that is
        # below the first delay index ``first`` whose delay is longer than s
        first = next(di for di, d in enumerate(layout.delays) if d > s)
        moves = [sel.state.u_past[d - s - 1] for d in layout.delays[first:]]
        u_in = by_thresholds(delay_from[first:], moves)
        i_next = c * i + (1.0 - c) * u_in
        p_next = model.step(model.local_of(sel.now, p), p, i_next)
        if first == 0:
            p, i = p_next, i_next
        else:
            p, i = select(delay_from[first - 1], p_next, p), select(delay_from[first - 1],
                                                                    i_next, i)
    return Prediction(p, i, model.local_of(sel.now, p), sel.now)


def shifted(u_past: list[ca.SX], u_now: ca.SX) -> list[ca.SX]:
    """The delay line after sending ``u_now``."""
    return [u_now, *u_past[:-1]]
