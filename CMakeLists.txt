cmake_minimum_required(VERSION 3.25)
project(legcal VERSION 0.1.0 DESCRIPTION "IMU lever-arm calibration for smart training pants" LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

# Host parts (CLI, tools, tests) need the host's libraries; a cross build only builds what runs on the target.
if(CMAKE_CROSSCOMPILING)
  set(_legcal_host_default OFF)
else()
  set(_legcal_host_default ON)
endif()
option(LEGCAL_HOST "Build host parts: CLI, tools, tests, benchmarks" ${_legcal_host_default})
option(LEGCAL_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(LEGCAL_BENCH "Build benchmarks (Google Benchmark, Ceres comparison)" ON)
option(LEGCAL_FUZZ "Build the libFuzzer targets of tests/fuzz (clang with LEGCAL_SANITIZE; the debug preset)" OFF)

find_program(LEGCAL_CCACHE ccache)
if(LEGCAL_CCACHE)
  set(CMAKE_C_COMPILER_LAUNCHER ${LEGCAL_CCACHE})
  set(CMAKE_CXX_COMPILER_LAUNCHER ${LEGCAL_CCACHE})
endif()

include(tools/cmake/LegcalWarnings.cmake)

option(LEGCAL_UBSAN_POINTER_CHECKS "With LEGCAL_SANITIZE: keep UBSan's pointer checks (alignment, null, ...)" ON)
if(LEGCAL_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
  # UBSan's pointer checks instrument every Eigen element access: in the Eigen-heavy translation units they cost as
  # much compile time as everything else together. The debug preset drops them (ASan still stops the bad access
  # they would name, and Eigen asserts its own alignment); the fuzz preset keeps them on every decoder.
  if(NOT LEGCAL_UBSAN_POINTER_CHECKS)
    add_compile_options(${LEGCAL_NO_UBSAN_POINTER_CHECKS})
  endif()
endif()

if(LEGCAL_FUZZ AND NOT (LEGCAL_SANITIZE AND CMAKE_CXX_COMPILER_ID MATCHES "Clang"))
  message(FATAL_ERROR "LEGCAL_FUZZ needs clang and LEGCAL_SANITIZE (the debug preset)")
endif()

add_subdirectory(common)
add_subdirectory(hal)
add_subdirectory(firmware)

if(LEGCAL_HOST)
  enable_testing()
  add_subdirectory(host)
  add_subdirectory(tools)
  add_subdirectory(tests)
endif()

if(CMAKE_CROSSCOMPILING)
  add_subdirectory(tests/target)
endif()

# The dependency rules of docs/dependencies.md, over the whole link graph: a forbidden edge fails the configure.
include(tools/cmake/LegcalDependencies.cmake)
legcal_check_dependencies(ROOT ${PROJECT_SOURCE_DIR} PRODUCTS legcal legcald legcal-hub-linux legcal_hub_m4f)
