"""Text never becomes code: hostile names and docs give C that compiles and defines nothing.

The C templates print every value through k2gen.codegen.escape.c_comment_text; a model
file's name is refused outside its safe set before it gets that far.
"""

from __future__ import annotations

import dataclasses
import shutil
import subprocess

import pytest

from k2gen.codegen.context import header_context
from k2gen.codegen.emit import emit_casadi_c, static_names
from k2gen.codegen.render import render
from k2gen.controllers import get_spec
from k2gen.native.build import BUILD_FLAGS

HOSTILE = [
    "v */ int evil = 1; /*",
    "// evil\n#define EVIL 1\n",
    "#define EVIL 2",
    "a\nb\r\n#define EVIL 3 /* x */",
    "nul\x00 and \x1b[31m and \x7f",
    "back\\\n#define EVIL 4",
    "tri ??/\n#define EVIL 5",
    "*/\n#define EVIL 6\n/*",
    "bidi \u202e evil \u2066 é § ≤ 漢字",
    "x" * 10_000 + "*/ int evil_long;",
]


def _hostile_spec(text: str):
    spec = get_spec("k2_ampc")
    calib = tuple(dataclasses.replace(f, doc=f"{f.doc} {text}", unit=f"{f.unit}{text}")
                  for f in spec.calib)
    outputs = tuple(dataclasses.replace(o, doc=text) for o in spec.outputs)
    return dataclasses.replace(spec, summary=f"{spec.summary} {text}", actuator=text,
                               calib=calib, outputs=outputs)


@pytest.mark.skipif(shutil.which("cc") is None, reason="needs a C compiler")
@pytest.mark.parametrize("text", HOSTILE, ids=range(len(HOSTILE)))
def test_hostile_text_compiles_and_defines_nothing(tmp_path, text) -> None:
    spec = _hostile_spec(text)
    ctx = header_context(spec)
    src = {**ctx, "casadi_code": emit_casadi_c(spec), "fn": static_names(spec)}
    folder = tmp_path / "k2_ampc"
    folder.mkdir()
    (folder / "k2_ampc.h").write_text(render("k2_ctrl.h.jinja", ctx), encoding="utf-8")
    (folder / "k2_ampc.c").write_text(render("k2_ctrl.c.jinja", src), encoding="utf-8")
    (folder / "k2_ampc_calib.c").write_text(render("k2_ctrl_calib.c.jinja", ctx),
                                            encoding="utf-8")
    for c_file in ("k2_ampc.c", "k2_ampc_calib.c"):
        subprocess.run(["cc", *BUILD_FLAGS, "-Wcomment", "-Wtrigraphs", "-c",
                        str(folder / c_file), "-o", str(tmp_path / f"{c_file}.o")],
                       check=True, capture_output=True, text=True)
    macros = subprocess.run(["cc", "-std=c99", "-E", "-dM", str(folder / "k2_ampc.h")],
                            check=True, capture_output=True, text=True).stdout
    assert "EVIL" not in macros and "evil" not in macros
    tokens = subprocess.run(["cc", "-std=c99", "-E", "-P", str(folder / "k2_ampc.h")],
                            check=True, capture_output=True, text=True).stdout
    assert "evil" not in tokens.lower()  # every occurrence stayed inside a comment


@pytest.mark.parametrize("text", HOSTILE + ['quote " and \\ and | pipe <b>bold</b>'],
                         ids=range(len(HOSTILE) + 1))
def test_hostile_text_keeps_the_a2l_and_the_guide_whole(tmp_path, text) -> None:
    from k2gen.codegen.context import a2l_context
    from k2gen.codegen.readme import readme_context
    from k2gen.ecu.a2l import strict_check

    spec = _hostile_spec(text)
    plain = _hostile_spec("benign")  # the same structure, harmless text
    a2l = render("k2_ctrl.a2l.jinja", a2l_context(spec))
    assert a2l.count("/begin CHARACTERISTIC") == len(spec.calib)
    assert len(a2l.splitlines()) == len(render("k2_ctrl.a2l.jinja",
                                               a2l_context(plain)).splitlines())
    path = tmp_path / "k2_ampc.a2l"
    path.write_text(a2l, encoding="utf-8")
    ok, said = strict_check(path)
    assert ok, said
    guide = render("README.md.jinja", readme_context([spec]))
    reference = render("README.md.jinja", readme_context([plain]))
    # every table row keeps its cells, and no line or HTML tag comes from the text
    cells = [line.count("|") - line.count("\\|") for line in guide.splitlines()
             if line.startswith("|")]
    assert cells == [line.count("|") for line in reference.splitlines() if line.startswith("|")]
    assert len(guide.splitlines()) == len(reference.splitlines())
    assert "<b>" not in guide  # HTML from the text is escaped
    assert not any(line.startswith(("#define", "# define")) for line in guide.splitlines())
