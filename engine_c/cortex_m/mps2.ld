/* Memory map of the ARM MPS2 boards QEMU models as mps2-an385 (Cortex-M3) and
 * mps2-an386 (Cortex-M4): ZBT SSRAM1 at 0 (4 MB, where the FPGA image runs code:
 * our "flash"), ZBT SSRAM2/3 at 0x20000000 (4 MB: data, bss, stack) and PSRAM at
 * 0x21000000 (16 MB: the full joint-q tables, 3.8 MB each, and the test vectors,
 * as a firmware would keep them in external memory-mapped flash). */
MEMORY
{
    FLASH (rx)  : ORIGIN = 0x00000000, LENGTH = 4M
    RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 4M
    PSRAM (r)   : ORIGIN = 0x21000000, LENGTH = 16M
}

STACK_SIZE = 64K;
ENTRY(reset_handler)

SECTIONS
{
    .text : {
        KEEP(*(.vectors))
        *(.text .text.*)
        *(.rodata .rodata.*)
        . = ALIGN(4);
    } > FLASH

    .ARM.exidx : { *(.ARM.exidx* .gnu.linkonce.armexidx.*) } > FLASH

    .vectors_data : { . = ALIGN(4); KEEP(*(.testdata .testdata.*)) } > PSRAM

    __data_load = LOADADDR(.data);
    .data : {
        . = ALIGN(4);
        __data_start = .;
        *(.data .data.*)
        . = ALIGN(4);
        __data_end = .;
    } > RAM AT > FLASH

    .bss (NOLOAD) : {
        . = ALIGN(4);
        __bss_start = .;
        *(.bss .bss.* COMMON)
        . = ALIGN(4);
        __bss_end = .;
    } > RAM

    .stack (NOLOAD) : {
        . = ALIGN(8);
        __stack_bottom = .;
        . += STACK_SIZE;
        __stack_top = .;
    } > RAM
}
