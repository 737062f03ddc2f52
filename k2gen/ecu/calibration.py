"""The two calibration patterns on a linked image, as a calibration tool sees them.

For an ELF (host or emulated Cortex-M): the A2L's addresses are filled from it with
a2ltool, and every CHARACTERISTIC must lie inside the calibration object at its field's
offset (the object's address from ``nm``, the offsets from the same compiler's
``offsetof``). On the emulated Cortex-M, a calibration value is then written through its
A2L address by QEMU's gdb stub while the controller runs, as INCA or CANape do over XCP, and
the outputs must change exactly as the same write made in C on the host changes them.
"""

from __future__ import annotations

import re
import subprocess
from dataclasses import dataclass, field
from pathlib import Path

from k2gen.codegen.context import a2l_context, c_literal
from k2gen.codegen.options import CodegenOptions
from k2gen.codegen.render import render
from k2gen.codegen.vectors import calib_field
from k2gen.controllers import get_spec
from k2gen.ecu import a2l, a2l_status, pil
from k2gen.errors import K2GenError
from k2gen.native.build import (
    BUILD_DIR,
    CROSS_CC,
    CROSS_TARGETS,
    GENERATED_DIR,
    require_tool,
)

#: the RAM instance ``make ecu`` links into the PIL image (``codegen --calib-symbol``)
RAM_SYMBOL = "k2_calib_ram"
_WORD = re.compile(r"^\s*\.(?:long|word|4byte)\s+(\d+)\s*$", re.MULTILINE)


def field_layout(prefix: str, cc: list[str], out_dir: Path,
                 include_dir: Path | None = None) -> tuple[dict[str, int], int]:
    """(field -> offset, sizeof) of ``<prefix>_calib`` as the compiler ``cc`` lays it out.

    Read from the assembly of a table of ``offsetof``s, so that it works for a cross
    compiler whose programs cannot run here.
    """
    spec = get_spec(prefix)
    names = [f.name for f in spec.calib]
    src = out_dir / f"{prefix}_calib_layout.c"
    entries = ", ".join([f"(unsigned int)offsetof({prefix}_calib, {n})" for n in names]
                        + [f"(unsigned int)sizeof({prefix}_calib)"])
    src.write_text(f'#include <stddef.h>\n#include "{prefix}.h"\n'
                   f"const unsigned int {prefix}_layout[] = {{{entries}}};\n")
    asm = src.with_suffix(".s")
    include_dir = include_dir or GENERATED_DIR / prefix
    subprocess.run([*cc, "-std=c99", "-O0", f"-I{include_dir}", "-S", str(src),
                    "-o", str(asm)], check=True, capture_output=True, text=True)
    words = [int(w) for w in _WORD.findall(asm.read_text())]
    if len(words) != len(names) + 1:
        raise K2GenError("calibration layout", f"{len(names) + 1} words in the assembly",
                         len(words))
    return dict(zip(names, words[:-1], strict=True)), words[-1]


def cross_cc(prefix: str) -> list[str]:
    """The Cortex-M compiler of ``prefix``, with its CPU flags."""
    target = CROSS_TARGETS[get_spec(prefix).real]
    return [require_tool(CROSS_CC, "gcc-arm-none-eabi"), *target.cpu_flags]


def a2l_text(prefix: str, options: CodegenOptions) -> str:
    """The A2L of the built-in ``prefix`` generated with ``options``."""
    return render("k2_ctrl.a2l.jinja", a2l_context(get_spec(prefix), options))


@dataclass
class AddressCheck:
    """An A2L updated from an ELF and checked against the calibration object's layout."""

    symbol: str
    base: int
    size: int
    characteristics: int
    findings: list[str] = field(default_factory=list)
    update: a2l.UpdateResult | None = None


def check_addresses(prefix: str, elf: Path, options: CodegenOptions, cc: list[str],
                    nm: str, out_dir: Path, source: Path | None = None,
                    include_dir: Path | None = None) -> AddressCheck:
    """Fill an A2L from ``elf`` and check every address against the calibration object.

    The status bits' MEASUREMENTs must sit at the status word's address, each masking its
    bit (:func:`k2gen.ecu.a2l_status.status_findings`).

    ``source``: the A2L (by default the built-in one generated with ``options``);
    ``include_dir``: the folder of ``<prefix>.h`` the image was built from.
    """
    out_dir.mkdir(parents=True, exist_ok=True)
    symbol = options.calib_object(prefix)
    if source is None:
        source = out_dir / f"{prefix}.{symbol}.a2l"
        source.write_text(a2l_text(prefix, options), encoding="utf-8")
    updated = out_dir / f"{prefix}.{symbol}.updated.a2l"
    update = a2l.update_from_elf(source, elf, updated, nm)
    text = updated.read_text()
    offsets, size = field_layout(prefix, cc, out_dir, include_dir)
    addresses = a2l.symbol_addresses(elf, nm)
    if symbol not in addresses:
        raise K2GenError("calibration object", f"a symbol of {elf.name}", symbol)
    base = addresses[symbol]
    findings = a2l.address_findings(text, symbol, base, offsets, size)
    spec = get_spec(prefix)
    findings += a2l_status.status_findings(text, spec.measurement("status"), spec.status_bits)
    if update.other_changes or update.addresses_left_zero:
        findings.append(f"the address update changed more than addresses: {update}")
    return AddressCheck(symbol, base, size, len(a2l.characteristic_addresses(text)), findings,
                        update)


@dataclass
class CalibWriteResult:
    """The RAM instance on the emulated Cortex-M: addresses, then a write through them."""

    prefix: str
    addresses: AddressCheck
    field_name: str
    value: str
    address: int
    hash_unwritten: str
    hash_written: str
    host_hash_written: str

    @property
    def changes_behaviour(self) -> bool:
        """The write changed the outputs, exactly as the same write in C on the host."""
        return (self.hash_written != self.hash_unwritten
                and self.hash_written == self.host_hash_written)

    @property
    def failures(self) -> list[str]:
        """What is wrong, in words (empty: passes)."""
        out = [f"RAM instance {self.addresses.symbol}: {f}" for f in self.addresses.findings]
        if not self.changes_behaviour:
            out.append(f"write of {self.field_name} = {self.value} through 0x{self.address:X}: "
                       f"hash {self.hash_unwritten} -> {self.hash_written}, host "
                       f"{self.host_hash_written}")
        return out


def new_value(prefix: str) -> tuple[str, str]:
    """(field, C literal): the calibration change the self-test's vectors record too."""
    spec = get_spec(prefix)
    name = calib_field(spec)
    f = next(f for f in spec.calib if f.name == name)
    value = f.default + 0.5 * (f.hi - f.default)
    spec.calibration({name: value})
    return name, c_literal(value, spec.real)


def check_ram_instance(prefix: str, build_dir: Path = BUILD_DIR,
                       symbol: str = RAM_SYMBOL) -> CalibWriteResult:
    """The RAM-instance pattern on the emulated Cortex-M, end to end."""
    out_dir = build_dir / "calib" / prefix
    pil.write_inputs(prefix, out_dir)
    instance = pil.CalibInstance(symbol)
    elf = pil.build_firmware(prefix, out_dir, calib=instance)
    options = CodegenOptions(calib_symbol=symbol)
    addresses = check_addresses(prefix, elf, options, cross_cc(prefix), "arm-none-eabi-nm",
                                out_dir)
    name, literal = new_value(prefix)
    updated = (out_dir / f"{prefix}.{symbol}.updated.a2l").read_text()
    address = a2l.characteristic_addresses(updated)[f"{symbol}.{name}"]
    unwritten = pil.run_qemu(prefix, elf)["hash"]
    written = pil.run_qemu_with_write(prefix, elf, address, literal)["hash"]
    host_dir = out_dir / "host"
    pil.write_inputs(prefix, host_dir)
    host = pil.build_host(prefix, host_dir, calib=pil.CalibInstance(symbol, (name, literal)))
    host_out = subprocess.run([str(host)], check=True, capture_output=True, text=True).stdout
    host_hash = re.search(r"^hash=(\w+)$", host_out, re.MULTILINE)
    return CalibWriteResult(prefix, addresses, name, literal, address, unwritten, written,
                            host_hash.group(1) if host_hash else "")

