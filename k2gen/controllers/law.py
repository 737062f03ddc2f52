"""What a control law contributes to a controller behind the front end.

A controller is the front end (:class:`k2gen.controllers.front_end.FrontEnd`) and one law;
:func:`k2gen.controllers.assemble.assemble` makes the two a
:class:`~k2gen.controllers.spec.ControllerSpec`. Every law declares its calibration fields,
the state entries, outputs and status bits it adds, and its initial state; then it computes
its move in one of two ways:

- :class:`MoveLaw`: one stage, ``move(fe, c, x_law)``, inside the step function;
- :class:`StagedLaw`: an iterative solver in three stages (``prepare`` builds the problem
  and the solver's start from the front end, ``iteration`` is one solver step the C calls a
  fixed number of times, ``finish`` turns the solution into the move).

Either way the law returns the current *before* the front end's gate (clutch open, no valid
calibration since init: 0 mA) and, where it has a solver, whether the solver held (status bit 8, the
first of a law's own).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import casadi as ca

from k2gen.controllers.front_end import FrontEndResult
from k2gen.controllers.spec import CalibField, Signal, StatusBit

#: what a law's initial state entries may be: symbols of the calibration or constants
InitEntry = ca.SX | ca.DM | float


@dataclass(frozen=True)
class LawResult:
    """A law's move and what comes with it.

    Attributes
    ----------
    u_ma : casadi.SX
        The current the law asks for, before the front end's gate.
    solver_ok : casadi.SX or None
        1 when the law's solver held, 0 when not (status bit 8); None for a law without one.
    state : list of casadi.SX
        The law's own state entries after the sample (:attr:`Law.state`).
    outputs : list of casadi.SX
        The step's outputs of :attr:`Law.outputs` not copied from the state, in order
        (single-stage laws only: a staged step returns only the front end's).
    flags : casadi.SX or float
        The law's status bits after its first (bit 8), as their sum (``2**9 * b9 + ...``).

    """

    u_ma: ca.SX
    solver_ok: ca.SX | None = None
    state: Sequence[ca.SX] = ()
    outputs: Sequence[ca.SX] = ()
    flags: ca.SX | float = 0.0


@dataclass(frozen=True)
class Prepared:
    """What a staged law's prepare computes, beside the front end's part of the carry.

    Attributes
    ----------
    carry : list of casadi.SX
        The law's part of what prepare hands to finish.
    start : casadi.SX
        The solver's first iterate.
    data : casadi.SX or None
        What every iteration reads and none changes (the packed QP), or None.
    data_name : str
        Name of ``data`` among prepare's outputs.
    pattern : casadi.SX or None
        A matrix whose sparsity the iteration is built for (the QP's constraint matrix).
    work_index : int or None
        Where the iterate holds 1 while a further iteration would change it and 0 once not:
        the C then ends the iterations early. None: every iteration runs.

    """

    carry: list[ca.SX]
    start: ca.SX
    data: ca.SX | None = None
    data_name: str = "data"
    pattern: ca.SX | None = None
    work_index: int | None = None


@runtime_checkable
class Law(Protocol):
    """What every law declares.

    ``fields`` go between the front end's bank and guard fields; ``state``, ``outputs``,
    ``outputs_from_state`` and ``status_bits`` follow the front end's; ``summary`` is the
    header's paragraph on the whole controller.
    """

    summary: str
    fields: tuple[CalibField, ...]
    state: tuple[Signal, ...]
    outputs: tuple[Signal, ...]
    outputs_from_state: tuple[tuple[str, str], ...]
    status_bits: tuple[StatusBit, ...]

    def initial_state(self, c: dict[str, ca.SX]) -> list[InitEntry]:
        """The law's state entries at init (``[]`` when it has none)."""
        ...


@runtime_checkable
class MoveLaw(Law, Protocol):
    """A law computed in the step function itself."""

    def move(self, fe: FrontEndResult, c: dict[str, ca.SX], x_law: list[ca.SX]) -> LawResult:
        """The move after the front end ``fe``; ``x_law`` the law's state entries."""
        ...


@runtime_checkable
class StagedLaw(Law, Protocol):
    """A law with an iterative solver: prepare, ``n_iter`` iterations, finish.

    Prepare and finish read the calibration fields they need from ``c`` (entries of the one
    calibration vector the stages take).
    """

    n_iter: int

    def prepare(self, fe: FrontEndResult, c: dict[str, ca.SX], x_law: list[ca.SX]
                ) -> Prepared:
        """The problem and the solver's start after the front end ``fe``."""
        ...

    def iteration(self, name: str, prepared: Prepared, real: str) -> ca.Function:
        """One solver step, ``([data,] it) -> it_next``, for the precision ``real``."""
        ...

    def finish(self, carry: ca.SX, it: ca.SX, c: dict[str, ca.SX], calib_ok: ca.SX,
               x_law: list[ca.SX], u_hold_ma: ca.SX) -> LawResult:
        """The move from the solver's last iterate ``it``.

        ``carry`` is the law's part of prepare's carry (:attr:`Prepared.carry`),
        ``u_hold_ma`` the current sent at the previous sample.
        """
        ...
