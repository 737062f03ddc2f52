"""The README's table of controllers is the catalogue's, with the figures the pages measured."""

from __future__ import annotations

from pathlib import Path

import pytest

from k2gen.controllers import catalogue
from k2gen.errors import K2GenError
from k2gen.studies.readme_table import (
    BEGIN,
    END,
    NOT_MEASURED,
    controllers_table,
    page_column,
    with_table,
)

ROOT = Path(__file__).resolve().parents[2]


def test_the_readme_table_is_what_the_catalogue_and_the_pages_give_today() -> None:
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    table = readme.split(BEGIN, 1)[1].split(END, 1)[0].strip()
    assert table == controllers_table(ROOT), "stale README table: run make readme"


def test_every_architecture_has_a_row_with_measured_figures() -> None:
    table = controllers_table(ROOT)
    for arch in catalogue.architectures():
        row = next(line for line in table.splitlines() if line.startswith(f"| `{arch.name}`"))
        if arch.shipped:
            assert NOT_MEASURED not in row, row
            assert row.count(" %") == 1


def test_page_column_reads_a_table_by_header(tmp_path: Path) -> None:
    page = tmp_path / "p.md"
    page.write_text("text\n\n| controller | level % | after % |\n|---|---|---|\n"
                    "| k2_x | 25 | 98.00 |\n| **k2_x** | all | **99.50** |\n\nmore\n"
                    "| controller | after % |\n|---|---|\n| k2_x | 1 |\n")
    assert page_column(page, "after %") == {"k2_x": ["98.00", "99.50"]}
    assert page_column(page, "missing") == {}
    assert page_column(tmp_path / "none.md", "after %") == {}


def test_an_entry_without_figures_says_not_measured_yet(tmp_path: Path) -> None:
    entry = catalogue.Architecture("k2_tmp", "a throw-away law", "k2gen.controllers.ampc:make_spec",
                                   "docs/robustness.md", shipped=False)
    with catalogue.temporary_entry(entry):
        row = controllers_table(ROOT).splitlines()[-3]
    assert row.startswith("| `k2_tmp` (not shipped) | a throw-away law |")
    assert row.count(NOT_MEASURED) == 2 * len(entry.precisions) + 1  # x86, target, rate


def test_with_table_replaces_only_between_the_markers() -> None:
    text = f"head\n{BEGIN}\nold\n{END}\ntail\n"
    assert with_table(text, "new") == f"head\n{BEGIN}\nnew\n{END}\ntail\n"
    with pytest.raises(K2GenError, match="README.md"):
        with_table("no markers", "new")
