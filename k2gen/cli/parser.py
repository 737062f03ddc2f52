"""The argument parser of ``python -m k2gen``: one subcommand per job of the Makefile."""

from __future__ import annotations

import argparse
import sys

from k2gen.actuator.envelope import ENVELOPES
from k2gen.cli.commands import (
    DOC_PAGES,
    EXIT_USAGE,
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

DESCRIPTION = ("k2gen: fixed-step C pressure controllers for the K2 clutch, generated from "
               "CasADi, and the jobs around them. Errors are one line and exit 2.")

class _Named(argparse.Action):
    """``--controllers``: remember that the user named them (``all_controllers`` False)."""

    def __call__(self, parser, namespace, values, option_string=None) -> None:  # noqa: D102
        setattr(namespace, self.dest, values)
        namespace.all_controllers = False


class _Parser(argparse.ArgumentParser):
    """argparse that reports a usage error on one line."""

    def error(self, message: str) -> None:  # type: ignore[override]
        print(f"k2gen: error: {message}", file=sys.stderr)
        raise SystemExit(EXIT_USAGE)


def make_parser() -> argparse.ArgumentParser:
    """The argument parser of ``python -m k2gen``."""
    parser = _Parser(prog="k2gen", description=DESCRIPTION)
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    names = catalogue.prefixes()

    def with_controllers(p: argparse.ArgumentParser) -> None:
        p.add_argument("--controllers", nargs="+", default=names, choices=names,
                       action=_Named)
        p.set_defaults(all_controllers=True)

    _add_identify(sub)
    _add_pipeline(sub, names, with_controllers)
    _add_campaign(sub)
    _add_studies(sub, with_controllers)
    return parser


def _add_identify(sub) -> None:
    p = sub.add_parser("identify", help="fit the actuator model to a log: the model file")
    p.add_argument("log", help="identification log, .csv or .mf4")
    p.add_argument("--validate", default=None, metavar="LOG", help="validation log")
    p.add_argument("--out", required=True, metavar="TOML", help="model file to write")
    p.add_argument("--report", default=None, metavar="DIR", help="report.md and plots")
    p.add_argument("--regions", type=int, default=1, help="pressure regions, chosen by fit")
    p.add_argument("--bands", default=None, metavar="P1,P2",
                   help="fixed region boundaries in bar (instead of --regions)")
    p.add_argument("--time", default="t_s")
    p.add_argument("--input", default="u_ma")
    p.add_argument("--output", default="p_bar")
    p.add_argument("--u-max", type=float, default=1000.0, help="current full scale, mA")
    p.add_argument("--p-max", type=float, default=42.0, help="pressure full scale, bar")
    p.add_argument("--max-delay", type=int, default=10, help="longest delay searched, samples")
    p.add_argument("--name", default=None, help="model name (default: the file's stem)")
    p.add_argument("--min-fit", type=float, default=70.0, help="least validation NRMSE, %%")
    p.add_argument("--force", action="store_true", help="write even below --min-fit")
    p.set_defaults(func=_cmd_identify)


def _add_pipeline(sub, names: list[str], with_controllers) -> None:
    """codegen, codegen-check, build, sil."""
    p = sub.add_parser("codegen", help="generate the C of every controller")
    with_controllers(p)
    p.add_argument("--out", default=str(GENERATED_DIR))
    p.add_argument("--model", default=None, metavar="TOML",
                   help="generate for this actuator model file (docs/model-file.md §1)")
    p.add_argument("--calib-symbol", default=None, metavar="NAME",
                   help="the A2L's CHARACTERISTICs name NAME.<field>: the integrator's RAM "
                   "instance of <prefix>_calib the step reads (default: page switching on "
                   "<prefix>_calib_default)")
    p.add_argument("--big-endian", action="store_true",
                   help="the A2L's BYTE_ORDER is MSB_FIRST (PowerPC e200 and other "
                   "big-endian targets)")
    p.set_defaults(func=_cmd_codegen)

    p = sub.add_parser("codegen-check", help="fail when generated/ differs from a fresh codegen")
    with_controllers(p)
    p.add_argument("--out", default=str(GENERATED_DIR))
    p.set_defaults(func=_cmd_codegen_check)

    p = sub.add_parser("build", help="build the host shared libraries")
    with_controllers(p)
    p.add_argument("--generated", default=str(GENERATED_DIR))
    p.set_defaults(func=_cmd_build)

    p = sub.add_parser("sil", help="closed loop against the reference plants, report and plots")
    doubles = catalogue.prefixes("double")
    p.set_defaults(all_controllers=True)
    p.add_argument("--controllers", nargs="+", default=doubles, choices=doubles, action=_Named,
                   help="float64 controllers; each runs with its float32 twin")
    p.add_argument("--out", default="out/sil")
    p.add_argument("--calib", action="append", default=[], metavar="FIELD=NUMBER")
    p.add_argument("--calib-file", default=None, metavar="JSON")
    p.add_argument("--model", default=None, metavar="TOML",
                   help="plant and controllers for this actuator model file")
    p.add_argument("--mdf", default=None, metavar="DIR",
                   help="also write every run as MDF4, channels named as in the A2L")
    p.add_argument("--plant", default=None, metavar="JSON",
                   help="run on this plant only: a line of a campaign's summary.md")
    p.set_defaults(func=_cmd_sil)


def _add_campaign(sub) -> None:
    p = sub.add_parser("campaign", help="Monte Carlo over an actuator envelope "
                                        "(docs/requirements.md §7, §8)")
    p.add_argument("--controllers", default="k2_ampc,k2_cmpc",
                   help="comma-separated prefixes")
    p.add_argument("--samples", type=int, default=10000, help="envelope samples (plants)")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--envelope", default="standard", choices=sorted(ENVELOPES),
                   help="standard: §7; hydraulics: §8's effects with 7's")
    p.add_argument("--out", default="out/campaign")
    p.add_argument("--model", default=None, metavar="TOML")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="an existing Dask scheduler, e.g. tcp://HOST:8786 (default: a "
                        "LocalCluster on this machine)")
    p.add_argument("--workers", type=int, default=None, help="local worker processes")
    p.add_argument("--soak-s", type=float, default=0.0, metavar="S",
                   help="also this much simulated operation per controller, 1 %% hostile")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_campaign)


def _add_studies(sub, with_controllers) -> None:
    """Ecu and the commands that write a page of docs/."""
    p = sub.add_parser("ecu", help="strict and cross builds, PIL on QEMU, MISRA, A2L, budgets")
    with_controllers(p)
    p.add_argument("--out", default="docs/ecu-report.md")
    p.set_defaults(func=_cmd_ecu)

    p = sub.add_parser("study", help="the estimator study, written to docs/estimators.md")
    p.add_argument("--out", default="docs/estimators.md")
    p.add_argument("--img", default="docs/img")
    p.set_defaults(func=_cmd_study)

    for command, (text, _, page, with_img) in DOC_PAGES.items():
        p = sub.add_parser(command, help=f"{text}: writes {page}")
        p.add_argument("--out", default=page)
        if with_img:
            p.add_argument("--img", default="docs/img")
        p.set_defaults(func=_cmd_doc_page)

    p = sub.add_parser("qp-bench", help="k2_cmpc against OSQP's generated code and DAQP")
    p.add_argument("--out", default="docs/qp-bench.md")
    p.set_defaults(func=_cmd_qp_bench)

    p = sub.add_parser("readme", help="the README's table of controllers, from the catalogue "
                       "and the figures of docs/bench.md, ecu-report.md and robustness.md")
    p.add_argument("--out", default="README.md", help="the README to rewrite the table of "
                   "(default: %(default)s)")
    p.set_defaults(func=_cmd_readme)

    p = sub.add_parser("bench", help="instructions per step under callgrind, against baseline")
    p.add_argument("--out", default="docs/bench.md")
    p.set_defaults(func=_cmd_bench)
