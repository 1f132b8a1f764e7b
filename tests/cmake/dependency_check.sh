#!/usr/bin/env bash
# The link-graph check of tools/cmake/LegcalDependencies.cmake on scratch projects (CMake only, no compiler): a tree
# laid out like legcal's whose edges follow docs/dependencies.md configures; each planted wrong edge fails the
# configure, and the message names that edge.
#   dependency_check.sh CMAKE ROOT      (ROOT: the repository, for the module)
set -euo pipefail
cmake_exe="$1"
root="$2"
dir="$(mktemp -d)"
trap 'rm -rf "$dir"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

# A project: common, hal + a port, firmware, a board, the sim board, host, tools (sim, eval), tests; PLANT is
# CMake code added at the end of the top level (the wrong edge), before the check runs.
make_project() {  # name plant
  local p="$dir/$1"
  mkdir -p "$p"/{common,hal/sim,firmware/app,firmware/boards/linux,firmware/boards/sim,host/io,host/calib,host/cli}
  mkdir -p "$p"/{tools/sim,tools/eval,tools/lab,tests/unit}
  lib() { printf 'add_library(%s INTERFACE)\n' "$2" >>"$p/$1/CMakeLists.txt"; }
  links() { printf 'target_link_libraries(%s INTERFACE %s)\n' "$2" "$3" >>"$p/$1/CMakeLists.txt"; }
  lib common c_common
  lib hal h_hal; links hal h_hal c_common
  lib hal/sim h_sim; links hal/sim h_sim h_hal
  lib firmware/app f_app; links firmware/app f_app "h_hal c_common"
  lib host/io io; links host/io io c_common
  lib firmware/boards/linux board_linux; links firmware/boards/linux board_linux "f_app h_sim io"
  lib tools/sim sim; links tools/sim sim io
  lib firmware/boards/sim board_sim; links firmware/boards/sim board_sim "f_app h_sim sim"
  lib host/calib calib; links host/calib calib "c_common io"
  lib host/cli cli; links host/cli cli calib
  lib tools/eval eval; links tools/eval eval "sim calib"
  lib tools/lab lab; links tools/lab lab "eval cli"
  lib tests/unit unit; links tests/unit unit "lab board_sim"
  printf 'add_test(NAME unit COMMAND true)\n' >>"$p/tests/unit/CMakeLists.txt"
  cat >"$p/CMakeLists.txt" <<CM
cmake_minimum_required(VERSION 3.25)
project(scratch NONE)
enable_testing()
foreach(d common hal hal/sim firmware/app host/io tools/sim firmware/boards/linux firmware/boards/sim host/calib
          host/cli tools/eval tools/lab tests/unit)
  add_subdirectory(\${d})
endforeach()
add_library(PkgConfig::MATIO INTERFACE IMPORTED)
$2
include($root/tools/cmake/LegcalDependencies.cmake)
legcal_check_dependencies(ROOT \${PROJECT_SOURCE_DIR} PRODUCTS cli board_linux)
CM
}

configure() {  # name -> status; output in $dir/name.log
  "$cmake_exe" -S "$dir/$1" -B "$dir/$1/build" >"$dir/$1.log" 2>&1
}

make_project clean ""
configure clean || fail "a clean graph fails the check: $(cat "$dir/clean.log")"

expect_failure() {  # name plant expected-message-regex [folder: the plant goes into its CMakeLists.txt instead]
  if [ $# -gt 3 ]; then
    make_project "$1" ""
    printf '%s\n' "$2" >>"$dir/$1/$4/CMakeLists.txt"
  else
    make_project "$1" "$2"
  fi
  if configure "$1"; then
    fail "$1: the configure passed with a planted wrong edge"
  fi
  grep -q "the link graph breaks the dependency rules" "$dir/$1.log" || fail "$1: failed for another reason: $(cat "$dir/$1.log")"
  grep -Eq "$3" "$dir/$1.log" || fail "$1: the message does not name the edge ($3): $(cat "$dir/$1.log")"
  echo "$1: refused ($(grep -Eo "$3" "$dir/$1.log" | head -n1))"
}

# Layers: firmware reaching into host, host into tools, tools into tests, a non-sim board into the simulator.
expect_failure firmware_to_host 'target_link_libraries(f_app INTERFACE calib)' 'f_app \(firmware/app\) links calib \(host/calib\)'
expect_failure host_to_tools 'target_link_libraries(calib INTERFACE sim)' 'calib \(host/calib\) links sim \(tools/sim\)'
expect_failure tools_to_tests 'target_link_libraries(eval INTERFACE unit)' 'eval \(tools/eval\) links unit \(tests/unit\)'
expect_failure board_to_sim 'target_link_libraries(board_linux INTERFACE sim)' 'board_linux \(firmware/boards/linux\) links sim \(tools/sim\)'
expect_failure common_to_hal 'target_link_libraries(c_common INTERFACE h_hal)' 'c_common \(common\) links h_hal \(hal\)'
# A product reaching a MAT-file reader through an allowed-looking chain (host/io -> an external library).
expect_failure product_matio 'target_link_libraries(io INTERFACE PkgConfig::MATIO)' 'product cli reaches PkgConfig::MATIO: cli -> calib -> .*PkgConfig::MATIO'
# Tests registered outside tests/: by tools/ itself, or by tools/ adding a tests/ folder.
expect_failure tools_test 'add_test(NAME t COMMAND true)' 'tools/sim registers tests' tools/sim
mkdir -p "$dir/tools_adds_tests/tests/simtests"
echo "add_test(NAME s COMMAND true)" >"$dir/tools_adds_tests/tests/simtests/CMakeLists.txt"
expect_failure tools_adds_tests 'add_subdirectory(${PROJECT_SOURCE_DIR}/tests/simtests ${CMAKE_CURRENT_BINARY_DIR}/st)' \
  'tools/sim registers the tests of tests/simtests' tools/sim
echo "dependency check: the clean graph passes, 8 planted wrong edges refused"
