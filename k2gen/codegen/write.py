"""The files of one controller folder, rendered in memory and written only when all succeed."""

from __future__ import annotations

from pathlib import Path

from k2gen.codegen.context import a2l_context, header_context
from k2gen.codegen.emit import casadi_source_name, emit_casadi_c
from k2gen.codegen.manifest import manifest_json
from k2gen.codegen.render import render
from k2gen.controllers import get_spec
from k2gen.controllers.spec import ControllerSpec


def controller_files(spec: ControllerSpec) -> dict[str, str]:
    """File name -> text of everything in ``generated/<prefix>/``."""
    ctx = header_context(spec)
    p = spec.prefix
    return {
        f"{p}.h": render("k2_ctrl.h.jinja", ctx),
        f"{p}.c": render("k2_ctrl.c.jinja", ctx),
        f"{p}.cdef": render("k2_ctrl.cdef.jinja", ctx),
        f"{p}.a2l": render("k2_ctrl.a2l.jinja", a2l_context(spec)),
        casadi_source_name(spec): emit_casadi_c(spec),
    }


def all_files(prefixes: list[str]) -> dict[str, str]:
    """Relative path -> text of every generated file, MANIFEST.json included."""
    files: dict[str, str] = {}
    for prefix in prefixes:
        for name, text in controller_files(get_spec(prefix)).items():
            files[f"{prefix}/{name}"] = text
    files["MANIFEST.json"] = manifest_json(files, prefixes)
    return files


def write_tree(out_dir: Path, files: dict[str, str]) -> list[Path]:
    """Write ``files`` below ``out_dir`` as UTF-8 with LF endings; return the paths."""
    written = []
    for rel, text in sorted(files.items()):
        path = out_dir / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        with open(path, "w", encoding="utf-8", newline="\n") as fh:
            fh.write(text)
        written.append(path)
    return written


def diff_tree(out_dir: Path, files: dict[str, str]) -> list[str]:
    """Relative paths whose bytes on disk differ from ``files`` (or are missing/extra)."""
    differing = []
    for rel, text in sorted(files.items()):
        path = out_dir / rel
        if not path.is_file() or path.read_bytes() != text.encode("utf-8"):
            differing.append(rel)
    prefixes = {rel.split("/")[0] for rel in files if "/" in rel}
    for prefix in sorted(prefixes):
        folder = out_dir / prefix
        if folder.is_dir():
            for path in sorted(folder.iterdir()):
                rel = f"{prefix}/{path.name}"
                if rel not in files:
                    differing.append(rel)
    return differing
