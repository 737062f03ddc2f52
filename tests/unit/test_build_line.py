"""One build line everywhere: every place that shows how to build a controller shows
k2gen.native.build.BUILD_LINE, the constant the tools build with."""

from __future__ import annotations

import re
from pathlib import Path

from k2gen.native.build import BUILD_FLAGS, BUILD_LINE

ROOT = Path(__file__).resolve().parents[2]
SHOWN = re.compile(r"\bcc -std=c99[^`\n]*")


def _places() -> list[Path]:
    return [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md")),
            ROOT / "generated" / "README.md", *sorted((ROOT / "generated").glob("*/*.h"))]


def test_every_build_line_shown_is_the_one_constant() -> None:
    found = 0
    for path in _places():
        text = " ".join(path.read_text(encoding="utf-8").replace(" * ", " ").split())
        for match in SHOWN.finditer(text):
            found += 1
            assert match.group(0).startswith(BUILD_LINE), (path.name, match.group(0))
    assert found >= 16  # the README, the docs, the guide and every header


def test_the_line_keeps_bit_exactness() -> None:
    assert "-ffp-contract=off" in BUILD_FLAGS and "-fno-fast-math" in BUILD_FLAGS
