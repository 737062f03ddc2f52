/* mps2.ld: memory map of the MPS2 FPGA images QEMU models (AN386 Cortex-M4, AN500 Cortex-M7):
 * code in ZBT SSRAM1 at 0x00000000, data and stack in ZBT SSRAM2/3 at 0x20000000. */
MEMORY
{
    CODE (rx) : ORIGIN = 0x00000000, LENGTH = 4M
    RAM (rwx) : ORIGIN = 0x20000000, LENGTH = 4M
}

STACK_SIZE = 0x4000;
ENTRY(pil_reset)

SECTIONS
{
    .vectors : { KEEP(*(.vectors)) } > CODE
    .text : { *(.text*) *(.rodata*) . = ALIGN(8); } > CODE
    .ARM.exidx : { *(.ARM.exidx*) } > CODE
    _data_load = LOADADDR(.data);
    .data : { _data_start = .; *(.data*) . = ALIGN(8); _data_end = .; } > RAM AT > CODE
    .bss (NOLOAD) : { _bss_start = .; *(.bss*) *(COMMON) . = ALIGN(8); _bss_end = .; } > RAM
    .stack (NOLOAD) : { . = ALIGN(8); _stack_bottom = .; . += STACK_SIZE; _stack_top = .; } > RAM
}
