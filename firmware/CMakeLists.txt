# firmware/: the hub's application code, built for the host (sim and linux boards, tests) and for the Cortex-M4F.
# It depends on common/ and the hal/ interfaces only; a board (boards/<name>/) is the only place that names a port.
add_subdirectory(sensing)
add_subdirectory(drivers)
add_subdirectory(storage)
add_subdirectory(link)
add_subdirectory(app)
add_subdirectory(boards)
