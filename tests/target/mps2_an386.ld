/* Linker script for QEMU's mps2-an386 (Cortex-M4 with FPU; Arm AN386 FPGA image on an MPS2 board).
 * Memory map, checked with `qemu-system-arm -M mps2-an386 -monitor stdio -S` and `info mtree` (QEMU 7.2):
 *   0x00000000-0x003fffff  mps.ssram1   4 MB  ZBT SSRAM 1: code ("FLASH" here: vector table, code, rodata)
 *   0x20000000-0x203fffff  mps.ssram23  4 MB  ZBT SSRAM 2+3: data
 *   (also 16 KB block RAM at 0x01000000 and 16 MB PSRAM at 0x21000000, unused)
 * QEMU loads the ELF's segments at their load addresses and the core takes SP and PC from the vector table at 0
 * (VTOR resets to 0). The startup code copies .data from its load address and zeroes .bss. */

ENTRY(Reset_Handler)

MEMORY
{
  FLASH (rx)  : ORIGIN = 0x00000000, LENGTH = 4M
  RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 4M
}

/* One stack (MSP) only: main and the handlers. Painted at reset; the image reports its high-water mark and fails
 * when it reaches the end. The default calibration (auto with the sensor-error model: a 51-parameter LM, two
 * 51 x 51 float accumulators with their chunk sums plus the damped system) needs about 80 KB of it. */
__stack_size = 128K;

SECTIONS
{
  .isr_vector : ALIGN(4)
  {
    KEEP(*(.isr_vector))
  } > FLASH

  .text : ALIGN(4)
  {
    *(.text .text.*)
    *(.glue_7) *(.glue_7t) *(.vfp11_veneer) *(.v4_bx)
    KEEP(*(.init)) KEEP(*(.fini))
  } > FLASH

  .rodata : ALIGN(4)
  {
    *(.rodata .rodata.*)
  } > FLASH

  /* Unwind tables: C++ is built with -fno-exceptions, but libgcc/libm objects may still carry them. */
  .ARM.extab : { *(.ARM.extab* .gnu.linkonce.armextab.*) } > FLASH
  .ARM.exidx :
  {
    __exidx_start = .;
    *(.ARM.exidx* .gnu.linkonce.armexidx.*)
    __exidx_end = .;
  } > FLASH

  .preinit_array : ALIGN(4)
  {
    __preinit_array_start = .;
    KEEP(*(.preinit_array))
    __preinit_array_end = .;
  } > FLASH
  .init_array : ALIGN(4)
  {
    __init_array_start = .;
    KEEP(*(SORT(.init_array.*)))
    KEEP(*(.init_array))
    __init_array_end = .;
  } > FLASH
  .fini_array : ALIGN(4)
  {
    KEEP(*(SORT(.fini_array.*)))
    KEEP(*(.fini_array))
  } > FLASH

  .data : ALIGN(8)
  {
    __data_start = .;
    *(.data .data.*)
    . = ALIGN(8);
    __data_end = .;
  } > RAM AT > FLASH
  __data_load = LOADADDR(.data);

  .bss (NOLOAD) : ALIGN(8)
  {
    __bss_start = .;
    *(.bss .bss.*)
    *(COMMON)
    . = ALIGN(8);
    __bss_end = .;
  } > RAM

  .stack (NOLOAD) : ALIGN(8)
  {
    __stack_bottom = .;
    . = . + __stack_size;
    . = ALIGN(8);
    __stack_top = .;
  } > RAM

  /* No heap: nothing in the image may allocate (the build checks that malloc is not linked). */
  end = .;
  _end = .;

}
