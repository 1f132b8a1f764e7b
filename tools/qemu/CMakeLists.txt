# QEMU TCG plugin counting guest instructions (see insncount.c). Host build only; loaded by qemu-system-arm.
add_library(legcal_insncount SHARED insncount.c)
set_target_properties(legcal_insncount PROPERTIES
  OUTPUT_NAME insncount
  C_STANDARD 11
  # QEMU itself is not built with ASan/UBSan or libFuzzer: the plugin must not pull their runtimes in.
  COMPILE_OPTIONS ""
  LINK_OPTIONS "")
target_compile_options(legcal_insncount PRIVATE -Wall -Wextra -Werror)

# Runs the Cortex-M4F test image with the plugin (twice: the count must repeat exactly); skips (77) when the
# image or qemu-system-arm is absent.
add_test(NAME target.insncount COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test_insncount.sh $<TARGET_FILE:legcal_insncount>)
set_tests_properties(target.insncount PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)

# The hub firmware image: on-hub recalibration against the host's golden, and its instruction budget.
add_test(NAME target.hub_image COMMAND ${PROJECT_SOURCE_DIR}/tests/cli/run_hub_image.sh $<TARGET_FILE:legcal_insncount>)
set_tests_properties(target.hub_image PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600)
