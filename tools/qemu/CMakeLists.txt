# QEMU TCG plugin counting guest instructions (see insncount.c). Host build only; loaded by qemu-system-arm.
add_library(legcal_insncount SHARED insncount.c)
set_target_properties(legcal_insncount PROPERTIES
  OUTPUT_NAME insncount
  C_STANDARD 11
  # QEMU itself is not built with ASan/UBSan or libFuzzer: the plugin must not pull their runtimes in.
  COMPILE_OPTIONS ""
  LINK_OPTIONS "")
target_compile_options(legcal_insncount PRIVATE -Wall -Wextra -Werror)
