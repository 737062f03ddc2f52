"""The argument parser of ``python -m k2gen``: one subcommand per job of the Makefile.

Every option has help text and shows its default; every value is checked here (by the
types of :mod:`k2gen.cli.checks`) before a command imports CasADi, scipy or Dask.
"""

from __future__ import annotations

import argparse
import sys

from k2gen.actuator.envelope import ENVELOPES
from k2gen.campaign.engine import DEFAULT_ENGINE, ENGINES, SOAK_MAX_S
from k2gen.cli import checks
from k2gen.cli.commands import (
    DOC_PAGES,
    EXIT_POOR_FIT,
    EXIT_USAGE,
    EXIT_VERDICT,
    _cmd_bench,
    _cmd_build,
    _cmd_campaign,
    _cmd_codegen,
    _cmd_codegen_check,
    _cmd_doc_page,
    _cmd_ecu,
    _cmd_identify,
    _cmd_qp_bench,
    _cmd_readme,
    _cmd_sil,
    _cmd_study,
)
from k2gen.controllers import catalogue
from k2gen.native.build import GENERATED_DIR

DESCRIPTION = (
    "k2gen: fixed-step C pressure controllers for the K2 clutch, generated from CasADi, and "
    f"the jobs around them. Exit codes: 0 done; {EXIT_VERDICT} a check failed (sil: a run "
    "fails its verdict or differs from its reference; codegen-check, ecu); "
    f"{EXIT_USAGE} bad input (one line on stderr); {EXIT_POOR_FIT} identify refused a fit "
    "(below --min-fit, or a time constant longer than a fifth of the log).")


class _Formatter(argparse.HelpFormatter):
    """Help that shows every option's default (unless its text already says it)."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        if ("default" in text or action.default in (None, argparse.SUPPRESS, False)
                or not action.option_strings):
            return text
        default = action.default
        if isinstance(default, list | tuple):
            default = " ".join(map(str, default))
        return f"{text} (default: {str(default).replace('%', '%%')})"


class _Controllers(argparse.Action):
    """``--controllers``: names separated by spaces, commas or both, checked against ``choices``.

    ``aliases`` maps a name the option also takes to the one it stands for (sil: a float32
    name to its float64 controller, which runs with its twin). Sets ``all_controllers``
    False: the user named them.
    """

    def __init__(self, option_strings, dest, known=(), aliases=None, **kwargs) -> None:
        self.known, self.aliases = list(known), dict(aliases or {})
        super().__init__(option_strings, dest, nargs="+", **kwargs)

    def __call__(self, parser, namespace, values, option_string=None) -> None:  # noqa: D102
        names = []
        for name in checks.name_list(values):
            name = self.aliases.get(name, name)
            if name not in self.known:
                raise argparse.ArgumentError(
                    self, f"invalid choice {name[:80]!r} (choose from {', '.join(self.known)})")
            if name not in names:
                names.append(name)
        if not names:
            raise argparse.ArgumentError(self, "expected at least one controller")
        setattr(namespace, self.dest, names)
        namespace.all_controllers = False


class _Parser(argparse.ArgumentParser):
    """argparse that reports a usage error on one line, and shows defaults in its help."""

    def __init__(self, *args, **kwargs) -> None:
        kwargs.setdefault("formatter_class", _Formatter)
        super().__init__(*args, **kwargs)

    def error(self, message: str) -> None:  # type: ignore[override]
        print(f"{self.prog}: error: {' '.join(message.split())}",
              file=sys.stderr)
        raise SystemExit(EXIT_USAGE)


def _with_controllers(p: argparse.ArgumentParser, names: list[str], help_text: str,
                      default: list[str] | None = None, aliases=None) -> None:
    default = names if default is None else default
    shown = "every one" if default == names else " ".join(default)
    p.add_argument("--controllers", default=default, known=names, aliases=aliases,
                   action=_Controllers, metavar="NAME",
                   help=f"{help_text}, separated by spaces or commas; one of "
                        f"{', '.join(names)} (default: {shown})")
    p.set_defaults(all_controllers=True)


def make_parser() -> argparse.ArgumentParser:
    """The argument parser of ``python -m k2gen``."""
    parser = _Parser(prog="k2gen", description=DESCRIPTION)
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    _add_identify(sub)
    _add_pipeline(sub)
    _add_campaign(sub)
    _add_studies(sub)
    return parser


def _add_identify(sub) -> None:
    p = sub.add_parser("identify", help="fit the actuator model to a log: the model file")
    p.add_argument("log", type=checks.input_file,
                   help="identification log, .csv (UTF-8, a header row) or .mf4")
    p.add_argument("--validate", default=None, metavar="LOG", type=checks.input_file,
                   help="validation log, the same form (default: judge on the log itself)")
    p.add_argument("--out", type=checks.output_file, required=True, metavar="TOML",
                   help="model file to write")
    p.add_argument("--report", type=checks.output_dir, default=None, metavar="DIR",
                   help="write report.md and plots into DIR (default: no report)")
    p.add_argument("--regions", type=checks.int_in(1, 6), default=None, metavar="N",
                   help="pressure regions, boundaries chosen by fit; not with --bands "
                        "(default: 1)")
    p.add_argument("--bands", default=None, metavar="P1,P2",
                   help="fixed region boundaries in bar, instead of --regions "
                        "(default: none)")
    p.add_argument("--time", default="t_s", metavar="COLUMN",
                   help="the log's time column or channel, s")
    p.add_argument("--input", default="u_ma", metavar="COLUMN",
                   help="the log's valve current column or channel, mA")
    p.add_argument("--output", default="p_bar", metavar="COLUMN",
                   help="the log's pressure column or channel, bar")
    p.add_argument("--u-max", type=checks.valve_limit("u_max_ma"), default=1000.0, metavar="MA",
                   help="current full scale, mA")
    p.add_argument("--p-max", type=checks.valve_limit("p_max_bar"), default=42.0, metavar="BAR",
                   help="pressure full scale, bar")
    p.add_argument("--max-delay", type=checks.int_in(0, 100), default=10, metavar="N",
                   help="longest delay searched, samples")
    p.add_argument("--name", type=checks.nonempty, default=None,
                   help="model name (default: the --out file's stem)")
    p.add_argument("--min-fit", type=checks.float_in(0.0, 100.0), default=70.0, metavar="PCT",
                   help=f"least NRMSE %% on the judged log; below it exit {EXIT_POOR_FIT}")
    p.add_argument("--force", action="store_true", help="write even below --min-fit")
    p.set_defaults(func=_cmd_identify)


def _add_pipeline(sub) -> None:
    """codegen, codegen-check, build, sil."""
    names = catalogue.prefixes()
    p = sub.add_parser("codegen", help="generate the C of every controller")
    _with_controllers(p, names, "controllers to generate")
    p.add_argument("--out", type=checks.output_dir, default=str(GENERATED_DIR), metavar="DIR",
                   help="folder to write (with --model: another folder than this default)")
    p.add_argument("--model", default=None, metavar="TOML", type=checks.input_file,
                   help="generate for this actuator model file (docs/model-file.md §1) "
                        "(default: the built-in models)")
    p.add_argument("--calib-symbol", default=None, metavar="NAME",
                   help="the A2L's CHARACTERISTICs name NAME.<field>: the integrator's RAM "
                   "instance of <prefix>_calib the step reads (default: page switching on "
                   "<prefix>_calib_default)")
    p.add_argument("--big-endian", action="store_true",
                   help="the A2L's BYTE_ORDER is MSB_FIRST (PowerPC e200 and other "
                   "big-endian targets)")
    p.set_defaults(func=_cmd_codegen)

    p = sub.add_parser("codegen-check", help="fail when generated/ differs from a fresh codegen")
    _with_controllers(p, names, "controllers to compare")
    p.add_argument("--out", type=checks.nonempty, default=str(GENERATED_DIR), metavar="DIR",
                   help="the generated folder to compare")
    p.set_defaults(func=_cmd_codegen_check)

    p = sub.add_parser("build", help="build the host shared libraries")
    _with_controllers(p, names, "controllers to build")
    p.add_argument("--generated", type=checks.nonempty, default=str(GENERATED_DIR), metavar="DIR",
                   help="the generated folder to build from")
    p.set_defaults(func=_cmd_build)

    p = sub.add_parser("sil", help="closed loop against the reference plants: verdict, "
                       "report and plots; exit 1 when a run fails")
    doubles = catalogue.prefixes("double")
    twins = {c.prefix: c.float64 for c in catalogue.controllers().values()
             if c.real != "double"}
    _with_controllers(p, doubles, "controllers (a float32 name stands for its float64 "
                      "controller); each runs with its float32 twin", aliases=twins)
    p.add_argument("--out", type=checks.output_dir, default=None, metavar="DIR",
                   help="folder of the reports and plots (default: out/sil, or "
                        "out/sil/<model file stem> with --model)")
    p.add_argument("--calib", action="append", default=[], metavar="FIELD=NUMBER",
                   help="a calibration field's value, repeatable; one controller only "
                        "(default: the calibration defaults)")
    p.add_argument("--calib-file", default=None, metavar="JSON", type=checks.json_object_file,
                   help="a JSON object of FIELD: NUMBER; one controller only (default: none)")
    p.add_argument("--model", default=None, metavar="TOML", type=checks.input_file,
                   help="plant and controllers for this actuator model file "
                        "(default: the built-in models)")
    p.add_argument("--mdf", type=checks.output_dir, default=None, metavar="DIR",
                   help="also write every run as MDF4, channels named as in the A2L "
                        "(default: none)")
    p.add_argument("--plant", default=None, metavar="JSON", type=checks.json_object,
                   help="run on this plant only: the JSON of a campaign's summary.md row "
                        "(default: every plant of the suite)")
    p.set_defaults(func=_cmd_sil)


def _add_campaign(sub) -> None:
    p = sub.add_parser("campaign", help="Monte Carlo over an actuator envelope "
                                        "(docs/requirements.md §7, §8)")
    _with_controllers(p, catalogue.prefixes(), "controllers to run",
                      default=["k2_ampc", "k2_cmpc"])
    p.add_argument("--samples", type=checks.int_in(1, 10_000_000), default=10000, metavar="N",
                   help="envelope samples (plants); 10000 takes tens of minutes")
    p.add_argument("--seed", type=checks.int_in(0, 2**32 - 1), default=1,
                   help="seed of the envelope's sampling")
    p.add_argument("--envelope", default="standard", choices=sorted(ENVELOPES),
                   help="standard: §7; hydraulics: §8's effects with 7's")
    p.add_argument("--out", type=checks.output_dir, default="out/campaign", metavar="DIR",
                   help="folder of the results, summary.md and maps")
    p.add_argument("--model", default=None, metavar="TOML", type=checks.input_file,
                   help="draw the envelope around this model file (default: the built-in "
                        "models)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   type=checks.scheduler_address,
                   help="an existing Dask scheduler, tcp://HOST:PORT; refused when its port "
                        f"does not answer within {checks.SCHEDULER_TIMEOUT_S:g} s (default: a "
                        "LocalCluster on this machine)")
    p.add_argument("--workers", type=checks.int_in(1, 1024), default=None, metavar="N",
                   help="local worker processes (default: one per core)")
    p.add_argument("--soak-s", type=checks.float_in(0.0, SOAK_MAX_S), default=0.0, metavar="S",
                   help="also this much simulated operation per controller, 1 %% hostile")
    p.add_argument("--engine", default=DEFAULT_ENGINE, choices=sorted(ENGINES),
                   help="what runs a chunk: numpy (numpy plant) or c (controller, plant and "
                        f"metrics in one C call); default {DEFAULT_ENGINE}")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_campaign)


def _add_studies(sub) -> None:
    """Ecu and the commands that write a page of docs/."""
    p = sub.add_parser("ecu", help="strict and cross builds, PIL on QEMU, MISRA, A2L, budgets")
    _with_controllers(p, catalogue.prefixes(), "controllers to check")
    p.add_argument("--out", type=checks.output_file, default="docs/ecu-report.md", metavar="MD",
                   help="report to write")
    p.set_defaults(func=_cmd_ecu)

    p = sub.add_parser("study", help="the estimator study, written to docs/estimators.md")
    p.add_argument("--out", type=checks.output_file, default="docs/estimators.md", metavar="MD",
                   help="page to write")
    p.add_argument("--img", type=checks.output_dir, default="docs/img", metavar="DIR",
                   help="folder of the plots")
    p.set_defaults(func=_cmd_study)

    for command, (text, _, page, with_img) in DOC_PAGES.items():
        p = sub.add_parser(command, help=f"{text}: writes {page}")
        p.add_argument("--out", type=checks.output_file, default=page, metavar="MD",
                       help="page to write")
        if with_img:
            p.add_argument("--img", type=checks.output_dir, default="docs/img", metavar="DIR",
                           help="folder of the plots")
        p.set_defaults(func=_cmd_doc_page)

    p = sub.add_parser("qp-bench", help="k2_cmpc against OSQP's generated code and DAQP")
    p.add_argument("--out", type=checks.output_file, default="docs/qp-bench.md", metavar="MD",
                   help="page to write")
    p.set_defaults(func=_cmd_qp_bench)

    p = sub.add_parser("readme", help="the README's table of controllers, from the catalogue "
                       "and the figures of docs/bench.md, ecu-report.md and robustness.md")
    p.add_argument("--out", type=checks.nonempty, default="README.md", metavar="MD",
                   help="the README to rewrite the table of")
    p.set_defaults(func=_cmd_readme)

    p = sub.add_parser("bench", help="instructions per step under callgrind, against baseline")
    p.add_argument("--out", type=checks.output_file, default="docs/bench.md", metavar="MD",
                   help="page to write")
    p.set_defaults(func=_cmd_bench)
