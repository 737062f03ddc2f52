"""``k2gen identify``: logs in, a model file and a report out, the fit judged on validation."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from k2gen.actuator.model import HammersteinModel
from k2gen.actuator.model_file import write_model_file
from k2gen.identify.fit import IdentifySettings, identify
from k2gen.identify.logs import ActuatorLog, read_log
from k2gen.identify.report import FitFigures, figures_markdown, fit_figures, plot_fit


@dataclass
class Identification:
    """A fitted model with its figures on every log (``role`` is identification/validation)."""

    model: HammersteinModel
    figures: list[tuple[str, FitFigures]] = field(default_factory=list)
    logs: list[ActuatorLog] = field(default_factory=list)

    @property
    def judged(self) -> FitFigures:
        """The figures the fit is judged by: validation when given, else identification."""
        return self.figures[-1][1]

    def fit_table(self) -> dict[str, float]:
        """The ``[fit]`` table of the model file."""
        ident = self.figures[0][1]
        fit = {"identification_nrmse_pct": round(ident.nrmse_pct, 3),
               "identification_max_abs_error_pct_pmax": round(ident.max_abs_error_pct_pmax, 4)}
        if len(self.figures) > 1:
            fit["validation_nrmse_pct"] = round(self.judged.nrmse_pct, 3)
            fit["validation_max_abs_error_pct_pmax"] = round(
                self.judged.max_abs_error_pct_pmax, 4)
        return fit


def run_identification(log_path: str | Path | ActuatorLog,
                       validate_path: str | Path | ActuatorLog | None,
                       settings: IdentifySettings, names: dict[str, str]) -> Identification:
    """Read the logs (both first, so a bad one stops everything), fit, measure.

    A log already read is taken as it is. ``names`` holds the ``time``, ``input`` and
    ``output`` column or channel names.
    """
    logs = [log if isinstance(log, ActuatorLog)
            else read_log(log, u_max_ma=settings.u_max_ma, **names)
            for log in (log_path, validate_path) if log is not None]
    model = identify(logs[0], settings)
    roles = ("identification", "validation")[:len(logs)]
    return Identification(model, [(role, fit_figures(model, log))
                                  for role, log in zip(roles, logs, strict=True)], logs)


def write_outputs(result: Identification, model_path: Path, report_dir: Path | None) -> None:
    """The model file (atomically) and, when asked, ``report.md`` with one PNG per log."""
    if report_dir is not None:
        report_dir.mkdir(parents=True, exist_ok=True)
        lines = [f"# Identification of {result.model.name}", "",
                 "Simulation (output) error: the model driven by the logged current alone.", "",
                 figures_markdown(result.model, result.figures)]
        for (role, fig), log in zip(result.figures, result.logs, strict=True):
            png = plot_fit(result.model, log, fig, report_dir / f"{role}.png")
            lines.append(f"![{role}: {log.source}]({png.name})\n")
        (report_dir / "report.md").write_text("\n".join(lines), encoding="utf-8")
    write_model_file(result.model, model_path, result.fit_table())
