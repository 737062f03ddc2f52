"""An independent plain-Python (IEEE double) implementation of k2_ampc, written from SPEC.md and the
module docstrings (not from the CasADi expressions), to cross-check the symbolic
formulation to ~1e-9."""

from __future__ import annotations

import math

P_MAX, U_MAX, TS = 42.0, 1000.0, 1e-3


class IndependentAmpc:
    """k2_ampc in floating point, statement by statement in physical terms."""

    def __init__(self, cal: dict[str, float]) -> None:
        self.c = cal
        self.reset()

    def reset(self) -> None:
        c = self.c
        self.pole = min(max(c["pole_init"], c["pole_min"]), c["pole_max"])
        self.gain = min(max(c["gain_init_bar_per_ma"], c["gain_min_bar_per_ma"]),
                        c["gain_max_bar_per_ma"])
        self.p_prev = self.w_prev = self.q = self.r_prev = 0.0
        self.prev_valid = False

    def step(self, p_meas: float, p_ref: float) -> tuple[float, int]:
        c = self.c
        status = 0
        meas_ok = c["p_meas_min_bar"] <= p_meas <= c["p_meas_max_bar"]
        if 0.0 <= p_ref <= P_MAX:
            r = p_ref
        else:
            status |= 2
            r = P_MAX if p_ref > P_MAX else 0.0 if p_ref < 0.0 else self.r_prev
        if meas_ok:
            p = p_meas
        else:
            status |= 1
            p = self.pole * self.p_prev + self.gain * self.w_prev
        # estimator: regressor in fractions of full scale
        x_p, x_w = self.p_prev / P_MAX, self.w_prev / U_MAX
        predicted = self.pole * x_p + self.gain * U_MAX / P_MAX * x_w
        e = p / P_MAX - predicted
        if meas_ok and self.prev_valid and abs(e) * P_MAX > c["est_deadband_bar"]:
            k = c["gamma"] * e / (x_p**2 + x_w**2 + c["eps_norm"])
            self.pole = min(max(self.pole + k * x_p, c["pole_min"]), c["pole_max"])
            self.gain = min(max(self.gain + k * x_w * P_MAX / U_MAX,
                                c["gain_min_bar_per_ma"]), c["gain_max_bar_per_ma"])
        # integral and one-step law: minimise Qp e1^2 + Qi q1^2 + R w^2
        q_try = self.q + (TS * (r - p) if meas_ok else 0.0)
        q_try = min(max(q_try, -c["q_int_max_bar_s"]), c["q_int_max_bar_s"])
        a, b = self.pole, self.gain
        qp, qi, rw = c["q_p"], c["q_int"], c["r_w"]
        # dJ/dw = 0 with p1 = a p + b w and q1 = q + Ts (r - p1)
        w_star = b * ((qp + qi * TS**2) * (r - a * p) + qi * TS * q_try) / (
            b**2 * (qp + qi * TS**2) + rw)
        w_max = U_MAX - c["u_dz_ma"]
        w = min(max(w_star, 0.0), w_max)
        if r <= c["r_open_bar"]:
            w, self.q = 0.0, 0.0
        elif 0.0 <= w_star <= w_max:
            self.q = q_try
        u = min(w + c["u_dz_ma"], U_MAX) if w > 0.0 else 0.0
        self.p_prev, self.w_prev, self.r_prev, self.prev_valid = p, w, r, meas_ok
        assert math.isfinite(u)
        return u, status
