"""The files of one controller folder, rendered in memory and written only when all succeed."""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path

from k2gen.actuator.model import SINGLE_MODEL, HammersteinModel
from k2gen.codegen.context import a2l_context, header_context
from k2gen.codegen.emit import emit_casadi_c, static_names
from k2gen.codegen.manifest import manifest_json
from k2gen.codegen.options import DEFAULT_OPTIONS, CodegenOptions
from k2gen.codegen.readme import readme_context
from k2gen.codegen.render import render
from k2gen.codegen.selftest import selftest_files
from k2gen.controllers import get_spec
from k2gen.controllers.spec import ControllerSpec


def controller_files(spec: ControllerSpec, options: CodegenOptions = DEFAULT_OPTIONS,
                     model: HammersteinModel = SINGLE_MODEL) -> dict[str, str]:
    """File name -> text of everything in ``generated/<prefix>/``, ``test/`` included.

    The self-test's vectors are recorded by building the controller's files on the host and
    running them in closed loop on ``model``'s plant.
    """
    ctx = header_context(spec, options)
    source_ctx = {**ctx, "casadi_code": emit_casadi_c(spec), "fn": static_names(spec)}
    p = spec.prefix
    sources = {
        f"{p}.h": render("k2_ctrl.h.jinja", ctx),
        f"{p}.c": render("k2_ctrl.c.jinja", source_ctx),
        f"{p}_calib.c": render("k2_ctrl_calib.c.jinja", ctx),
        f"{p}.cdef": render("k2_ctrl.cdef.jinja", ctx),
    }
    return {**sources, f"{p}.a2l": render("k2_ctrl.a2l.jinja", a2l_context(spec, options)),
            **selftest_files(spec, sources, model)}


def all_files(prefixes: list[str], specs: Mapping[str, ControllerSpec] | None = None,
              options: CodegenOptions = DEFAULT_OPTIONS,
              model: HammersteinModel = SINGLE_MODEL) -> dict[str, str]:
    """Relative path -> text of every generated file, MANIFEST.json included.

    ``specs`` gives the spec of each prefix (``codegen --model``, with that file's ``model``
    for the recorded vectors' plant); by default the built-in ones. ``options``: the
    calibration object the A2L names and its byte order (``--calib-symbol``,
    ``--big-endian``).
    """
    chosen = [specs[p] if specs else get_spec(p) for p in prefixes]
    files: dict[str, str] = {}
    for spec in chosen:
        for name, text in controller_files(spec, options, model).items():
            files[f"{spec.prefix}/{name}"] = text
    files["README.md"] = render("README.md.jinja", readme_context(chosen, options))
    files["MANIFEST.json"] = manifest_json(files, chosen)
    return files


def write_tree(out_dir: Path, files: dict[str, str]) -> list[Path]:
    """Write ``files`` below ``out_dir`` as UTF-8 with LF endings; return the paths.

    A file whose bytes are already there is left alone (its time too, so nothing is rebuilt),
    and a changed one is replaced whole, through a temporary file: processes that generate
    the same folder at once (campaign workers) never see half a file.
    """
    written = []
    for rel, text in sorted(files.items()):
        path = out_dir / rel
        data = text.encode("utf-8")
        written.append(path)
        if path.is_file() and path.read_bytes() == data:
            continue
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
        tmp.write_bytes(data)
        os.replace(tmp, path)
    return written


def diff_dirs(fresh: Path, committed: Path) -> list[str]:
    """Relative paths whose bytes differ between two trees, or that only one of them has."""
    def files_below(root: Path) -> dict[str, bytes]:
        return {p.relative_to(root).as_posix(): p.read_bytes()
                for p in sorted(root.rglob("*")) if p.is_file()}

    a, b = files_below(fresh), files_below(committed)
    return sorted(rel for rel in set(a) | set(b) if a.get(rel) != b.get(rel))
