/* The hub firmware image on QEMU's mps2-an386, held to the budget of the MCU class the hub is designed for:
 * 512 KB flash, 128 KB RAM (an STM32F4/G4-class Cortex-M4F). QEMU's board has 4 MB of each; the regions below use
 * only the first 512 KB and 128 KB, so the link itself fails when the firmware outgrows the budget.
 * The stack size is the measured high-water mark of the on-hub recalibration (55.5 KB: the sensor-error solve,
 * its sandwich covariance factored in the solver's own normal equations) plus a margin; the image's own check fails
 * when the mark comes within 1 KB of the end. */
ENTRY(Reset_Handler)

MEMORY
{
  FLASH (rx)  : ORIGIN = 0x00000000, LENGTH = 512K
  RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 128K
}

__stack_size = 60K;

INCLUDE sections.ld
