"""What ``make ecu`` measured: one record per controller and the whole run."""

from __future__ import annotations

from dataclasses import dataclass, field

from k2gen.ecu import a2l, calibration, misra, pil


@dataclass
class ControllerResult:
    """Everything measured for one controller; ``failures`` empty means it passes."""

    prefix: str
    target: str
    strict_builds: dict[str, bool] = field(default_factory=dict)
    symbol_findings: list[str] = field(default_factory=list)
    cycles: list[list[str]] = field(default_factory=list)
    static_stack_bytes: int = 0
    stack_externals: list[str] = field(default_factory=list)
    size: dict[str, int] = field(default_factory=dict)
    pil: pil.PilResult | None = None
    baseline_pil: pil.PilResult | None = None  # the hand-written twin, where there is one
    a2l_check: tuple[bool, str] = (False, "")
    a2l_update: a2l.UpdateResult | None = None
    #: the committed A2L (page switching) against the PIL image: what is wrong, if anything
    page_addresses: calibration.AddressCheck | None = None
    #: the RAM instance (codegen --calib-symbol) on its own image, and a write through it
    ram_instance: calibration.CalibWriteResult | None = None
    #: the generated self-test on the emulated target: 0, or the first group that failed
    selftest: int | None = None
    failures: list[str] = field(default_factory=list)

    @property
    def baseline_ratio(self) -> float | None:
        """Mean instructions per step on target, generated over hand-written."""
        if self.pil is None or self.baseline_pil is None:
            return None
        return self.pil.instructions_per_step / self.baseline_pil.instructions_per_step


@dataclass
class EcuResult:
    """All controllers, MISRA over all of them, and the report text."""

    controllers: list[ControllerResult]
    misra: misra.MisraResult
    report_md: str = ""

    @property
    def failures(self) -> list[str]:
        """Every failure, prefixed with the controller it concerns."""
        out = [f"{c.prefix}: {f}" for c in self.controllers for f in c.failures]
        out += [f"MISRA finding not in the deviation list: {f.file}:{f.line} rule {f.rule}"
                for f in self.misra.undeviated]
        return out
