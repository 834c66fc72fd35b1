/*
 * Memory map of Arm's MPS2 board with the AN386 FPGA image (Cortex-M4 with FPU), as QEMU's
 * mps2-an386 machine models it: ZBT SSRAM1 at 0x00000000 holds code and the vector table (it is
 * where the CPU fetches its reset vector), ZBT SSRAM2/3 at 0x20000000 hold data.
 * Part of pdcodegen's firmware example (not generated).
 */
ENTRY(Reset_Handler)

MEMORY
{
    FLASH (rx)  : ORIGIN = 0x00000000, LENGTH = 4M
    RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 4M
}

/* The stack grows down from the top of RAM; the build fails if the data leave it less. */
__stack_top = ORIGIN(RAM) + LENGTH(RAM);
__stack_min_size = 16K;

SECTIONS
{
    .text :
    {
        KEEP(*(.vectors))
        *(.text .text.*)
        *(.rodata .rodata.*)
        . = ALIGN(4);
    } > FLASH

    /* unwind tables that libgcc and libm objects may carry */
    .ARM.exidx :
    {
        *(.ARM.exidx* .gnu.linkonce.armexidx.*)
    } > FLASH

    .data :
    {
        . = ALIGN(4);
        __data_start = .;
        *(.data .data.*)
        . = ALIGN(4);
        __data_end = .;
    } > RAM AT > FLASH
    __data_load = LOADADDR(.data);

    .bss (NOLOAD) :
    {
        . = ALIGN(4);
        __bss_start = .;
        *(.bss .bss.* COMMON)
        . = ALIGN(4);
        __bss_end = .;
    } > RAM

    ASSERT(__stack_top - __bss_end >= __stack_min_size, "RAM too small for the stack")
}
