"""The exact multi-MPC bank: 11 condensed QPs at the thesis's horizons, solved by DAQP.

This is the thesis's bank as written, with which ``docs/mmpc.md`` reproduces Table 1 (the
generated ``k2_mmpc`` takes its model from the valve bank instead): every controller's QP
is solved exactly (dual active set) over its full horizon (Hp = Hc = 150, 20 for the 10th).
Its model never changes, so its condensed matrices are built once; each sample only the
linear term and the bounds move. Every controller's state estimate runs every sample.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from k2gen.controllers.mmpc_table import (
    DISTURBANCE_GAIN,
    P_MAX_BAR,
    SLACK_WEIGHT,
    THESIS_BANK,
    U_MAX_MA,
    MpcSettings,
    SwitchState,
    select_controller,
)


@dataclass
class CondensedMpc:
    """One controller's QP, built once from its fixed model.

    The decision is one increment per sample (the thesis's problem itself, Hc = Hp) and
    one slack: ``w = w_prev + T v``, ``y = y_free + Phi v``.
    """

    settings: MpcSettings
    phi: np.ndarray = field(init=False)
    hessian: np.ndarray = field(init=False)
    G: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        s, hp = self.settings, self.settings.hp
        starts = list(range(hp))
        ends = [*starts[1:], hp]
        lengths = np.array([e - b for b, e in zip(starts, ends, strict=True)])
        n = len(starts)
        a, b = s.region.pole, s.region.gain_bar_per_ma
        # gamma[i, j]: effect of w_j on y at step i+1 (0-based i, j)
        gamma = np.zeros((hp, hp))
        for i in range(hp):
            for j in range(i + 1):
                gamma[i, j] = a ** (i - j) * b
        # tri[j, m]: how many increments of block m the input of step j has received
        tri = np.array([[float(np.clip(j - st + 1, 0, ln)) for st, ln in
                         zip(starts, lengths, strict=True)] for j in range(hp)])
        self.phi = gamma @ tri
        self._ends = np.array(ends)
        h = np.zeros((n + 1, n + 1))
        h[:n, :n] = 2.0 * (s.q_p * self.phi.T @ self.phi + s.r * np.diag(lengths))
        h[n, n] = 2.0 * SLACK_WEIGHT
        self.hessian = h
        # rows at the block ends, where a ramp has its extremes: w <= w_hi, -w <= 0,
        # -v <= -dw_min, y - slack <= P_max; then -slack <= 0
        at_ends = tri[self._ends - 1]
        self._y_rows = self._ends - 1
        zero = np.zeros((n, 1))
        self.G = np.block([[at_ends, zero], [-at_ends, zero], [-np.eye(n), zero],
                           [self.phi[self._y_rows], -np.ones((n, 1))],
                           [np.zeros((1, n)), -np.ones((1, 1))]])
        self._free_x = np.array([a ** (i + 1) for i in range(hp)])
        self._free_w = gamma.sum(axis=1)

    def first_move(self, x_hat: float, d_hat: float, w_prev: float, r_bar: float) -> float:
        """Solve the QP of this sample; return the first increment, mA."""
        import daqp

        s, n = self.settings, len(self._ends)
        y_free = self._free_x * x_hat + self._free_w * w_prev + d_hat
        f = np.zeros(n + 1)
        f[:n] = -2.0 * s.q_p * self.phi.T @ (r_bar - y_free)
        f[n] = SLACK_WEIGHT  # rho (s^2 + s): an exact penalty, as in the generated QP
        # no lower than the fastest descent dw_min allows: w may start above w_max after a
        # switch
        w_hi = np.maximum(s.w_max_ma, w_prev + self._ends * s.dw_min_ma) - w_prev
        h = np.concatenate([w_hi, np.full(n, w_prev), np.full(n, -s.dw_min_ma),
                            P_MAX_BAR - y_free[self._y_rows], [0.0]])
        x, _, flag, _ = daqp.solve(self.hessian, f, self.G, h, np.full(len(h), -1e30))
        if flag < 1:
            raise RuntimeError(f"DAQP exit flag {flag} in controller {s.number}")
        return float(x[0])


@dataclass
class Estimate:
    """One controller's state estimate: model pressure, disturbance, last virtual input."""

    x_bar: float = 0.0
    d_bar: float = 0.0
    w_ma: float = 0.0


def _w_of_current(u_ma: float, s: MpcSettings) -> float:
    return max(u_ma - s.region.u_dz_ma, 0.0)


class ExactBank:
    """The multi-MPC of the thesis as a closed-loop controller (``reset``/``step``).

    Parameters
    ----------
    bank : tuple of MpcSettings
        The 11 controllers (the thesis's by default).
    switching : bool
        ``False`` keeps the controller that the first sample above ``R_OPEN_BAR`` selects:
        the same run without a switch, for the bumpless test.

    """

    def __init__(self, bank: tuple[MpcSettings, ...] = THESIS_BANK,
                 switching: bool = True) -> None:
        self.mpcs = {s.number: CondensedMpc(s) for s in bank}
        self.switching = switching
        self.reset()

    def reset(self) -> None:
        """All estimates at rest, controller 11 active."""
        self.estimates = {k: Estimate() for k in self.mpcs}
        self.switch = SwitchState()
        self.u_prev_ma = 0.0
        self.active_log: list[int] = []

    def _choose(self, p_meas_bar: float, r_bar: float) -> int:
        previous = self.switch.active
        chosen = select_controller(self.switch, p_meas_bar, r_bar)
        if not self.switching and previous != 11 and chosen != 11:
            self.switch.active = chosen = previous
        return chosen

    def step(self, p_meas_bar: float, p_ref_bar: float) -> tuple[float, int]:
        """One sample: update every estimate, solve the active QP, return (u mA, status 0)."""
        r = min(max(p_ref_bar, 0.0), P_MAX_BAR)
        for k, est in self.estimates.items():
            # the estimate as of now: the model moved with the input that acted, and the
            # disturbance follows what the model misses
            est.d_bar += DISTURBANCE_GAIN * (p_meas_bar - est.x_bar - est.d_bar)
            est.w_ma = _w_of_current(self.u_prev_ma, self.mpcs[k].settings)
        active = self._choose(p_meas_bar, r)
        s = self.mpcs[active].settings
        est = self.estimates[active]
        w = est.w_ma + self.mpcs[active].first_move(est.x_bar, est.d_bar, est.w_ma, r)
        w = min(max(w, 0.0), U_MAX_MA - s.region.u_dz_ma)
        u = w + s.region.u_dz_ma if w > 0.0 else 0.0
        for k, e in self.estimates.items():
            reg = self.mpcs[k].settings.region
            e.x_bar = reg.pole * e.x_bar + reg.gain_bar_per_ma * _w_of_current(
                u, self.mpcs[k].settings)
        self.u_prev_ma = u
        self.active_log.append(active)
        return u, 0
