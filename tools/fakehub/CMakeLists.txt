find_package(CLI11 REQUIRED)
# The simulated hub of the daemon's integration tests and benchmark (a library, and a process for the shell tests).
add_library(legcal_fake_hub_lib STATIC fake_hub.cpp)
target_include_directories(legcal_fake_hub_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(legcal_fake_hub_lib PUBLIC legcal_host_link legcal_sim PRIVATE legcal_warnings)

add_executable(legcal_fake_hub main.cpp)
target_link_libraries(legcal_fake_hub PRIVATE legcal_fake_hub_lib CLI11::CLI11 legcal_warnings)
legcal_glue_target(legcal_fake_hub)
