"""generated/MANIFEST.json: tool versions, spec hashes and file hashes, byte-stable."""

from __future__ import annotations

import hashlib
import json

import casadi as ca

from k2gen import __version__
from k2gen.controllers.spec import ControllerSpec


def _sha256(text: str) -> str:
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def spec_hash(spec: ControllerSpec) -> str:
    """Hash of what defines a controller: its CasADi functions and calibration table."""
    parts = [spec.real, repr(spec.limits), str(spec.step), str(spec.init)]
    parts += [repr(f) for f in spec.calib] + [repr(c) for c in spec.cross_checks]
    parts.append(spec.step.serialize())
    parts.append(spec.init.serialize())
    return _sha256("\n".join(parts))


def _entry(spec: ControllerSpec) -> dict[str, str]:
    entry = {"real": spec.real, "spec_sha256": spec_hash(spec)}
    if spec.actuator:
        entry["actuator"] = spec.actuator
    return entry


def manifest_json(files: dict[str, str], specs: list[ControllerSpec]) -> str:
    """The manifest text: sorted keys, no timestamps, trailing newline."""
    doc = {
        "tools": {"k2gen": __version__, "casadi": ca.__version__},
        "controllers": {s.prefix: _entry(s) for s in specs},
        "files": {rel: _sha256(text) for rel, text in sorted(files.items())},
    }
    return json.dumps(doc, indent=2, sort_keys=True) + "\n"
