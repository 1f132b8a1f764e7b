# Post-build check of the target image: prints flash and RAM use, and fails when the final link contains newlib's
# heap (malloc, free and friends, unless they are the image's own traps in startup.cpp), stdio's printf family,
# C++ exceptions or operator new/delete. Usage:
#   cmake -DELF=image.elf -DNM=arm-none-eabi-nm -DSIZE=arm-none-eabi-size -P check_image.cmake
if(NOT DEFINED NAME)
  get_filename_component(NAME ${ELF} NAME_WE)
endif()
foreach(v ELF NM SIZE)
  if(NOT DEFINED ${v})
    message(FATAL_ERROR "check_image.cmake: ${v} not set")
  endif()
endforeach()

execute_process(COMMAND ${SIZE} -A -d ${ELF} OUTPUT_VARIABLE size_out RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "check_image.cmake: ${SIZE} failed on ${ELF}")
endif()
# Flash: everything loaded into the code SRAM at 0x0 (including .data's initial values); RAM: everything at
# 0x2000_0000 (.data, .bss, the stack).
set(flash 0)
set(ram 0)
set(detail "")
string(REPLACE "\n" ";" lines "${size_out}")
foreach(line IN LISTS lines)
  if(line MATCHES "^(\\.[A-Za-z0-9_.]+)[ \t]+([0-9]+)[ \t]+([0-9]+)")
    set(name ${CMAKE_MATCH_1})
    set(bytes ${CMAKE_MATCH_2})
    set(addr ${CMAKE_MATCH_3})
    if(bytes EQUAL 0 OR addr EQUAL 0 AND NOT name STREQUAL ".isr_vector")
      continue()
    endif()
    if(addr LESS 536870912)  # 0x20000000
      math(EXPR flash "${flash} + ${bytes}")
    else()
      math(EXPR ram "${ram} + ${bytes}")
      if(name STREQUAL ".data")
        math(EXPR flash "${flash} + ${bytes}")  # its load image
      endif()
    endif()
    string(APPEND detail " ${name}=${bytes}")
  endif()
endforeach()
set(data_note "")
if(DEFINED EXCLUDE_SYMBOL)
  # Test data embedded in flash (a recorded window) is not firmware: report the firmware's own flash too.
  execute_process(COMMAND ${NM} ${ELF} OUTPUT_VARIABLE nm_syms)
  if(nm_syms MATCHES "([0-9a-f]+) [A-Za-z] ${EXCLUDE_SYMBOL}\n" AND nm_syms MATCHES "([0-9a-f]+) [A-Za-z] ${EXCLUDE_SYMBOL}\n")
    set(start_hex ${CMAKE_MATCH_1})
  endif()
  if(nm_syms MATCHES "([0-9a-f]+) [A-Za-z] ${EXCLUDE_SYMBOL}_end\n")
    set(end_hex ${CMAKE_MATCH_1})
  endif()
  if(DEFINED start_hex AND DEFINED end_hex)
    math(EXPR data_bytes "0x${end_hex} - 0x${start_hex}")
    math(EXPR firmware_flash "${flash} - ${data_bytes}")
    set(data_note ", of which ${data_bytes} bytes embedded test data (${EXCLUDE_SYMBOL}): firmware flash ${firmware_flash} bytes")
  endif()
endif()
message(STATUS "${NAME}: flash ${flash} bytes, RAM ${ram} bytes${data_note} (sections:${detail})")

execute_process(COMMAND ${NM} ${ELF} OUTPUT_VARIABLE nm_out RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "check_image.cmake: ${NM} failed on ${ELF}")
endif()
set(forbidden
  _malloc_r _free_r _calloc_r _realloc_r _malloc_trim_r __malloc_av_ _sbrk _sbrk_r
  __cxa_throw __cxa_allocate_exception __cxa_begin_catch __gxx_personality_v0
  _Znwj _Znaj _ZdlPv _ZdlPvj _ZdaPv _ZdaPvj
  printf _printf_r vprintf vfprintf _vfprintf_r fprintf iprintf fiprintf _vfiprintf_r sprintf snprintf vsnprintf
  _svfprintf_r _svfiprintf_r puts _puts_r)
# malloc, free, calloc, realloc: only as the image's traps (startup.cpp, which also defines the marker).
set(heap_entry malloc free calloc realloc)
set(found "")
set(heap_seen "")
set(have_trap_marker FALSE)
string(REPLACE "\n" ";" symbols "${nm_out}")
foreach(line IN LISTS symbols)
  # "address type name" for defined symbols, "         U name" for undefined ones.
  if(line MATCHES "[ \t]([A-Za-z])[ \t]+([^ \t]+)$")
    set(sym "${CMAKE_MATCH_2}")
    list(FIND forbidden "${sym}" idx)
    if(NOT idx EQUAL -1)
      list(APPEND found "${sym}")
    endif()
    list(FIND heap_entry "${sym}" idx)
    if(NOT idx EQUAL -1)
      list(APPEND heap_seen "${sym}")
    endif()
    if(sym STREQUAL "legcal_heap_trap_marker")
      set(have_trap_marker TRUE)
    endif()
  endif()
endforeach()
if(heap_seen AND NOT have_trap_marker)
  list(APPEND found ${heap_seen})
endif()
if(found)
  list(REMOVE_DUPLICATES found)
  message(FATAL_ERROR "${NAME}: the image links forbidden symbols: ${found}\n"
                      "(heap, stdio printf, exceptions or operator new/delete; see the .map file next to the ELF "
                      "for who pulled them in)")
endif()
message(STATUS "${NAME}: no heap (malloc/free are traps), printf, __cxa_throw or operator new in the image")
