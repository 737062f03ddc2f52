"""Writing the model file (docs/model-file.md §1): TOML through tomli-w, never half-written.

Reading is :func:`k2gen.actuator.model.read_model_file`; both use the layout of the spec.
"""

from __future__ import annotations

import hashlib
import math
import os
import tempfile
import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import tomli_w

from k2gen.actuator.model import HammersteinModel, model_from_mapping


def model_to_mapping(model: HammersteinModel,
                     fit: Mapping[str, float] | None = None) -> dict[str, Any]:
    """The TOML document of ``model`` in the key order of docs/model-file.md §1."""
    lim = model.limits
    doc: dict[str, Any] = {
        "name": model.name, "ts_s": lim.ts_s, "u_max_ma": lim.u_max_ma,
        "p_max_bar": lim.p_max_bar, "delay_samples": model.delay_samples,
        "lag_s": model.lag_s, "region": [],
    }
    for reg in model.regions:
        row: dict[str, Any] = {}
        if not math.isinf(reg.p_upper_bar):
            row["p_upper_bar"] = reg.p_upper_bar
        row.update(u_dz_ma=reg.u_dz_ma, pole=reg.pole, gain_bar_per_ma=reg.gain_bar_per_ma)
        doc["region"].append(row)
    if model.hydraulics:
        doc["hydraulics"] = {k: float(v) for k, v in model.hydraulics}
    if fit:
        doc["fit"] = {k: float(v) for k, v in fit.items()}
    return doc


def model_toml(model: HammersteinModel, fit: Mapping[str, float] | None = None) -> str:
    """The model file's text: top-level keys, one ``[[region]]`` each, ``[hydraulics]``, ``[fit]``.

    tomli-w formats every value; the tables are written one by one because tomli-w would
    fold short ones into an inline array, and docs/model-file.md §1 shows ``[[region]]`` tables.
    """
    doc = model_to_mapping(model, fit)
    regions, fit_doc = doc.pop("region"), doc.pop("fit", None)
    hyd_doc = doc.pop("hydraulics", None)
    parts = [tomli_w.dumps(doc)]
    parts += [f"[[region]]\n{tomli_w.dumps(row)}" for row in regions]
    if hyd_doc:
        parts.append(f"[hydraulics]\n{tomli_w.dumps(hyd_doc)}")
    if fit_doc:
        parts.append(f"[fit]\n{tomli_w.dumps(fit_doc)}")
    return "\n".join(parts)


def write_model_file(model: HammersteinModel, path: str | Path,
                     fit: Mapping[str, float] | None = None) -> Path:
    """Write ``model`` (and the ``[fit]`` figures) to ``path`` atomically.

    The text goes to a temporary file in the same folder, is read back and validated, and
    only then renamed over ``path``: a failure leaves no model file, old or half-new.
    """
    path = Path(path)
    text = model_toml(model, fit)
    model_from_mapping(tomllib.loads(text), path.name)  # what we write must read back
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="\n") as fh:
            fh.write(text)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def file_sha256(path: str | Path) -> str:
    """SHA-256 of a file's bytes, hex: what headers and manifests name a model file by."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()
