"""``generated/<prefix>/test/``: the recorded vectors and the self-test an integrator compiles."""

from __future__ import annotations

from typing import Any

from k2gen import __version__
from k2gen.actuator.model import SINGLE_MODEL, HammersteinModel
from k2gen.codegen.escape import Code
from k2gen.codegen.render import render
from k2gen.codegen.vectors import (
    FNV_OFFSET,
    FNV_PRIME,
    TORN_SAMPLES,
    Recording,
    canonical_nan,
    record,
)
from k2gen.controllers.spec import ControllerSpec
from k2gen.native.build import BUILD_LINE

#: values per line of the arrays
PER_LINE = 4


def _array(values: list[int], digits: int) -> str:
    """The body of a C array initialiser: hex literals, ``PER_LINE`` a line."""
    lines = []
    for i in range(0, len(values), PER_LINE):
        chunk = values[i:i + PER_LINE]
        lines.append("    " + ", ".join(f"0x{v:0{digits}X}" for v in chunk))
    return Code(",\n".join(lines))


def selftest_context(spec: ControllerSpec, rec: Recording) -> dict[str, Any]:
    """Everything the three test files print."""
    double = spec.real == "double"
    digits = 16 if double else 8
    return {
        "prefix": spec.prefix,
        "PREFIX": spec.prefix.upper(),
        "k2gen_version": __version__,
        "real": spec.real,
        "bits_t": "uint64_t" if double else "uint32_t",
        "n_bytes": 8 if double else 4,
        "n": len(rec.u),
        "groups": [{"name": g.name, "start": g.start, "stop": g.stop, "number": i + 1,
                    "NAME": g.name.upper().replace(" ", "_").replace("IEEE_", ""),
                    "hash": f"0x{h:08X}u"}
                   for i, (g, h) in enumerate(zip(rec.groups, rec.group_hash, strict=True))],
        "group_starts": ", ".join(f"{g.start}u" for g in rec.groups) + f", {len(rec.u)}u",
        "group_hashes": ", ".join(f"0x{h:08X}u" for h in rec.group_hash),
        "group_names": ", ".join(f'"{g.name}"' for g in rec.groups),
        "p_meas": _array(rec.p_meas, digits),
        "p_ref": _array(rec.p_ref, digits),
        "u": _array(rec.u, digits),
        "status": _array(rec.status, 1),
        "writes": [{"sample": w.sample, "field": w.field, "bits": f"0x{w.bits:0{digits}X}"}
                   for w in rec.writes],
        "outputs": [s.name for s in spec.outputs],
        "nan_bits": f"0x{canonical_nan(spec.real):0{digits}X}",
        "exp_mask": "0x7FF0000000000000" if double else "0x7F800000",
        "man_mask": "0x000FFFFFFFFFFFFF" if double else "0x007FFFFF",
        "fnv_offset": f"{FNV_OFFSET}u",
        "fnv_prime": f"{FNV_PRIME}u",
        "torn_samples": TORN_SAMPLES,
        "build_line": BUILD_LINE,
    }


def selftest_files(spec: ControllerSpec, sources: dict[str, str],
                   model: HammersteinModel = SINGLE_MODEL) -> dict[str, str]:
    """Relative path (below the controller's folder) -> text of the self-test's files.

    ``sources`` are the controller's own files (name -> text), built on the host to record
    the vectors.
    """
    ctx = selftest_context(spec, record(spec, sources, model))
    p = spec.prefix
    return {
        f"test/{p}_vectors.h": render("selftest_vectors.h.jinja", ctx),
        f"test/{p}_selftest.h": render("selftest.h.jinja", ctx),
        f"test/{p}_selftest.c": render("selftest.c.jinja", ctx),
    }
