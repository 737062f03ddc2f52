"""The README's table of controllers: the catalogue's entries with the figures the pages measured.

Every row is one architecture of :mod:`k2gen.controllers.catalogue`; its figures are read
from the pages that measure them (``docs/bench.md`` for x86 instructions, ``docs/ecu-report.md``
for the emulated Cortex-M, ``docs/robustness.md`` for the envelope pass rate), never typed.
``make readme`` rewrites the table between its two marker lines; a test fails when the
README's table is not what the pages and the catalogue give today.
"""

from __future__ import annotations

import re
from pathlib import Path

from k2gen.controllers import catalogue
from k2gen.errors import K2GenError

BEGIN = "<!-- controllers-table:begin -->"
END = "<!-- controllers-table:end -->"
NOT_MEASURED = "not measured yet"
BENCH_PAGE, ECU_PAGE, ROBUSTNESS_PAGE = (Path("docs/bench.md"), Path("docs/ecu-report.md"),
                                         Path("docs/robustness.md"))


def _cells(line: str) -> list[str]:
    return [c.strip().strip("*").strip() for c in line.strip().strip("|").split("|")]


def page_column(page: Path, column: str, key: str = "controller") -> dict[str, list[str]]:
    """The cells of ``column`` in the first table of ``page`` that has it, by ``key`` cell.

    A row's key may repeat (one row per level); its cells are kept in page order. A page
    that does not exist yet gives no figures.
    """
    if not page.is_file():
        return {}
    values: dict[str, list[str]] = {}
    header: list[str] | None = None
    for line in page.read_text(encoding="utf-8").splitlines():
        if not line.startswith("|"):
            if header is not None and values:
                break
            header = None
            continue
        cells = _cells(line)
        if header is None:
            header = cells if column in cells and key in cells else None
        elif not set(line) <= set("|-: "):
            values.setdefault(cells[header.index(key)], []).append(
                cells[header.index(column)])
    return values


def _first_number(cell: str) -> str:
    match = re.match(r"[\d,]+(\.\d+)?", cell)
    return f"{float(match.group(0).replace(',', '')):,.0f}" if match else NOT_MEASURED


def _per_precision(arch: catalogue.Architecture, column: dict[str, list[str]]) -> str:
    figures = [_first_number(column[p][0]) if p in column else NOT_MEASURED
               for p in arch.prefixes]
    return " / ".join(figures)


def controllers_table(root: Path = Path(".")) -> str:
    """The Markdown table of every architecture in the catalogue, with its measured figures."""
    x86 = page_column(root / BENCH_PAGE, "generated instr/step")
    target = page_column(root / ECU_PAGE, "instr/step mean / max")
    after = page_column(root / ROBUSTNESS_PAGE, "after %")
    levels = page_column(root / ROBUSTNESS_PAGE, "level %")
    lines = ["| controller | architecture | x86 instr/step, float64 / float32 "
             "| Cortex-M7 / M4F instr/step, mean | envelope pass rate | page |",
             "|---|---|---|---|---|---|"]
    for arch in catalogue.architectures():
        rate = NOT_MEASURED
        if arch.name in after and "all" in levels.get(arch.name, []):
            rate = f"{after[arch.name][levels[arch.name].index('all')]} %"
        shipped = "" if arch.shipped else " (not shipped)"
        lines.append(f"| `{arch.name}`{shipped} | {arch.title} | {_per_precision(arch, x86)} "
                     f"| {_per_precision(arch, target)} | {rate} | [{arch.page}]({arch.page}) |")
    sources = ", ".join(f"`{p}`" for p in (BENCH_PAGE, ECU_PAGE, ROBUSTNESS_PAGE))
    lines += ["", f"Each controller also ships as a float32 twin `<name>_f32`. Figures from "
              f"{sources} (`make bench`, `make ecu`, `make robustness`); the pass rate is "
              f"over the reachable runs of 10,000 envelope plants x 3 step levels. This "
              f"table is written by `make readme`."]
    return "\n".join(lines)


def with_table(readme: str, table: str, name: str = "README.md") -> str:
    """``readme`` with the text between its marker lines replaced by ``table``.

    Raises
    ------
    K2GenError
        When the README lacks one of the two marker lines.

    """
    if BEGIN not in readme or END not in readme or readme.index(BEGIN) > readme.index(END):
        raise K2GenError(name, f"the marker lines {BEGIN} and {END}, in that order",
                         "missing")
    head, rest = readme.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    return f"{head}{BEGIN}\n{table}\n{END}{tail}"


def write_readme_table(readme_path: Path = Path("README.md")) -> str:
    """Rewrite the controllers table of ``readme_path`` from the catalogue and the pages."""
    root = readme_path.resolve().parent
    try:
        readme = readme_path.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise K2GenError(str(readme_path), "a UTF-8 text file", "other bytes") from None
    text = with_table(readme, controllers_table(root), str(readme_path))
    readme_path.write_text(text, encoding="utf-8")
    return text
