"""Closed loop: a controller (generated C or Python reference) x a plant x a scenario."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from k2gen.actuator.plant import Plant
from k2gen.sil.scenarios import Scenario


class Controller(Protocol):
    """What the loop needs of a controller: reset, then one step per sample."""

    def reset(self) -> None:
        """Start from the initial state."""

    def step(self, p_meas_bar: float, p_ref_bar: float) -> tuple[float, int]:
        """Return the command in mA and the status bits."""


@dataclass(frozen=True)
class Trajectory:
    """One closed-loop run, one entry per sample."""

    scenario: str
    plant: str
    t_s: np.ndarray
    r_bar: np.ndarray
    p_bar: np.ndarray
    p_meas_bar: np.ndarray
    u_ma: np.ndarray
    status: np.ndarray


def run_closed_loop(controller: Controller, plant: Plant, scenario: Scenario,
                    p_meas_override: dict[int, float] | None = None) -> Trajectory:
    """Run ``scenario`` with ``controller`` on ``plant`` from rest.

    At sample k the sensor reads ``p(k)``, the controller returns ``u(k)`` and the
    plant moves to ``p(k+1)``. ``p_meas_override`` replaces chosen readings (fault
    injection).
    """
    controller.reset()
    plant.reset()
    n = len(scenario.r_bar)
    p = np.empty(n)
    pm = np.empty(n)
    u = np.empty(n)
    status = np.empty(n, dtype=np.uint32)
    override = p_meas_override or {}
    for k in range(n):
        p[k] = plant.p_bar
        pm[k] = override.get(k, plant.measure())
        u[k], status[k] = controller.step(pm[k], float(scenario.r_bar[k]))
        plant.step(u[k])
    return Trajectory(scenario.name, plant.model.name, scenario.t_s, scenario.r_bar.copy(), p,
                      pm, u, status)
