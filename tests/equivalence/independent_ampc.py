"""An independent plain-Python (IEEE double) implementation of k2_ampc, written from
docs/requirements.md and the module docstrings (k2gen.symbolic.valve_bank,
k2gen.controllers.front_end, k2gen.symbolic.pfc), not from the CasADi expressions, to
cross-check the symbolic formulation to ~1e-9."""

from __future__ import annotations

import math

P_MAX, U_MAX, TS = 42.0, 1000.0, 1e-3
DELAYS = (0, 1, 2, 3)
N_LAGS = 3
HORIZON = 3
#: base index -> number of regions (the thesis's single and three-region models)
REGIONS = (1, 3)


def _clamp(x: float, lo: float, hi: float) -> float:
    return min(max(x, lo), hi)


class IndependentAmpc:
    """k2_ampc in floating point, statement by statement in physical terms."""

    def __init__(self, cal: dict[str, float]) -> None:
        self.c = cal
        self.reset()

    def reset(self) -> None:
        self.offset, self.factor, self.bias = 0.0, 1.0, 0.0
        self.p_prev = self.r_prev = 0.0
        self.prev_valid = False
        self.n_hyp = len(REGIONS) * len(DELAYS) * N_LAGS
        self.hyp = self.n_hyp - 1
        self.u_past = [0.0] * (max(DELAYS) + 1)
        self.currents = [[0.0] * N_LAGS for _ in DELAYS]
        self.errors = [0.0] * self.n_hyp

    def _local(self, b: int, p: float, corrected: bool = True) -> tuple[float, float, float]:
        """Pole, gain, dead zone of base b at p, regions blended, correction applied."""
        c = self.c

        def reg(j: int) -> tuple[float, float, float]:
            return (c[f"m{b}_r{j}_pole"], c[f"m{b}_r{j}_gain_bar_per_ma"],
                    c[f"m{b}_r{j}_u_dz_ma"])

        pole, gain, dz = reg(0)
        for j in range(REGIONS[b] - 1):
            share = _clamp((p - c[f"m{b}_r{j}_p_upper_bar"]) / c["blend_width_bar"] + 0.5,
                           0.0, 1.0)
            lo, hi = reg(j), reg(j + 1)
            pole += share * (hi[0] - lo[0])
            gain += share * (hi[1] - lo[1])
            dz += share * (hi[2] - lo[2])
        if not corrected:
            return pole, gain, dz
        return pole + self.offset, gain * self.factor, dz

    def _judged(self, b: int, p: float) -> tuple[float, float, float]:
        """Base b as the bank judges it: a base not in use part of the way back to nominal."""
        pole, gain, dz = self._local(b, p)
        if b == self.hyp // (len(DELAYS) * N_LAGS):
            return pole, gain, dz
        nominal = self._local(b, p, corrected=False)
        back = self.c["bank_nominal_others"]
        return pole + back * (nominal[0] - pole), gain + back * (nominal[1] - gain), dz

    def _model(self, loc: tuple[float, float, float], p: float, i: float) -> float:
        return loc[0] * p + loc[1] * max(i - loc[2], 0.0) + self.bias

    def step(self, p_meas: float, p_ref: float) -> tuple[float, int]:
        c = self.c
        status = 0
        meas_ok = c["p_meas_min_bar"] <= p_meas <= c["p_meas_max_bar"]
        if 0.0 <= p_ref <= P_MAX:
            r = p_ref
        else:
            status |= 2
            r = P_MAX if p_ref > P_MAX else 0.0 if p_ref < 0.0 else self.r_prev
        lags = [c[f"lag_pole_{li + 1}"] for li in range(N_LAGS)]
        # the current that acted over the last sample, per delay and lag
        for d, delay in enumerate(DELAYS):
            for li, lp in enumerate(lags):
                self.currents[d][li] = lp * self.currents[d][li] + (1 - lp) * self.u_past[delay]
        hyps = [(b, d, li) for b in range(len(REGIONS)) for d in range(len(DELAYS))
                for li in range(N_LAGS)]
        prev = [self._local(b, self.p_prev) for b in range(len(REGIONS))]
        judged = [self._judged(b, self.p_prev) for b in range(len(REGIONS))]
        predicted = [self._model(judged[b], self.p_prev, self.currents[d][li])
                     for b, d, li in hyps]
        p = p_meas if meas_ok else predicted[self.hyp]
        if not meas_ok:
            status |= 1
        valid = meas_ok and self.prev_valid
        errors = [p - q for q in predicted]
        if valid:
            self.errors = [c["select_memory"] * j + e * e
                           for j, e in zip(self.errors, errors, strict=True)]
        used = self.hyp
        best = 0
        for h in range(1, self.n_hyp):
            if self.errors[h] < self.errors[best]:
                best = h
        floor = 1e-4
        if self.errors[best] + floor < c["switch_ratio"] * (self.errors[used] + floor):
            self.hyp = best
        # estimator (normalized gradient) and bias, on the hypothesis that was in use
        cal_ok = _calib_ok_relations(c)
        e_used = errors[used]
        if valid and cal_ok:
            b, d, li = hyps[used]
            pole, gain, dz = prev[b]
            w = max(self.currents[d][li] - dz, 0.0)
            x_p, x_w = self.p_prev / P_MAX, w / U_MAX
            err_n = e_used / P_MAX
            if abs(e_used) > c["est_deadband_bar"]:
                k = c["gamma"] * err_n / (x_p ** 2 + x_w ** 2 + c["eps_norm"])
                new_offset = _clamp(self.offset + k * x_p, -c["pole_offset_max"],
                                    c["pole_offset_max"])
                d_gain = k * x_w * (P_MAX / U_MAX)
                new_factor = _clamp(self.factor * (1 + d_gain / gain), c["gain_factor_min"],
                                    c["gain_factor_max"])
                self.offset, self.factor = new_offset, new_factor
            self.bias += c["bias_gain"] * e_used
        if hyps[self.hyp][0] != hyps[used][0]:
            # a correction learnt on one base means nothing on another
            self.offset, self.factor = 0.0, 1.0
        # prediction through the delay of the hypothesis now in use
        b, d, li = hyps[self.hyp]
        lp = lags[li]
        pp, ii = p, self.currents[d][li]
        for s in range(DELAYS[d]):
            ii = lp * ii + (1 - lp) * self.u_past[DELAYS[d] - s - 1]
            pp = self._model(self._local(b, pp), pp, ii)
        pole, gain, dz = self._local(b, pp)
        # one move over the coincidence horizon, with the move weight
        free_p, free_i, forced_p, forced_i = pp, ii, 0.0, 0.0
        for _ in range(HORIZON):
            free_i = lp * free_i
            forced_i = lp * forced_i + (1 - lp)
            free_p = pole * free_p + gain * (free_i - dz) + self.bias
            forced_p = pole * forced_p + gain * forced_i
        share = min(1.0, gain / c["ref_pole_gain_ref"]) if c["ref_pole_gain_ref"] > 0 else 1.0
        target = r - (1.0 - (1.0 - c["ref_pole"]) * share) ** 3 * (r - pp)
        mw = c["move_weight"]
        u_free = (forced_p * (target - free_p) + mw * self.u_past[0]) / (forced_p ** 2 + mw)
        u = _clamp(u_free, 0.0, U_MAX)
        if r <= c["r_open_bar"] or not cal_ok:
            u = 0.0
        if not cal_ok:
            status |= 4
        self.u_past = [u, *self.u_past[:-1]]
        self.p_prev, self.r_prev, self.prev_valid = p, r, meas_ok
        assert math.isfinite(u)
        self.pred_error = e_used if valid else 0.0
        return u, status


def _calib_ok_relations(c: dict[str, float]) -> bool:
    """The default calibration is valid; only the relations are checked here."""
    return c["gain_factor_min"] < c["gain_factor_max"]
