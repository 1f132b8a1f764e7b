add_subdirectory(sim)
if(LEGCAL_BENCH)
  add_subdirectory(bench)
endif()
