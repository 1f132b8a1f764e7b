/* Ends the HIL guest with a status: writes it to QEMU's isa-debug-exit port (iobase 0xf4), and QEMU exits with
 * 2 * status + 1. Static, so it runs from the initramfs. usage: hil-exit STATUS (above 127 is sent as 127). */
#include <stdio.h>
#include <stdlib.h>
#include <sys/io.h>

int main(int argc, char** argv) {
  if (argc != 2) {
    fprintf(stderr, "usage: hil-exit STATUS\n");
    return 2;
  }
  unsigned long status = strtoul(argv[1], NULL, 10);
  if (status > 127) {
    status = 127; /* QEMU's exit status is 8 bits: 2 * 127 + 1 */
  }
  if (ioperm(0xf4, 4, 1) != 0) {
    perror("hil-exit: ioperm(0xf4)");
    return 1;
  }
  outl((unsigned)status, 0xf4);
  fprintf(stderr, "hil-exit: QEMU has no isa-debug-exit device at 0xf4\n");
  return 1;
}
