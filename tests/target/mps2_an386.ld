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

INCLUDE sections.ld
