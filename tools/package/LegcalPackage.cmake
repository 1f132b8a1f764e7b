# Debian packages of the host programs (tools/run package): CPack's DEB generator, one package per component.
#   legcal            legcal (CLI), legcald, its systemd unit, udev rule and conffile /etc/legcal/legcald.conf,
#                     manual pages, bash completion; maintainer scripts in tools/package/debian
#   legcal-lab        the lab's programs: legcal-lab (simulator, evaluation, dataset readers), the hub firmware as
#                     Linux programs legcal-hub-sim (a simulated suit) and legcal-hub-linux
# The install rules cover only what `legcal_package_files` builds, and `install` does not build `all` first
# (CMAKE_SKIP_INSTALL_ALL_DEPENDENCY in the top-level CMakeLists.txt): the package is made from the binaries the
# guest preset already built for the HIL tests, without a build of its own.
set(LEGCAL_PACKAGE_MAINTAINER "legcal maintainers <maintainers@legcal.example>"
    CACHE STRING "Maintainer field of the Debian packages (name <address>)")
set(_pkg ${PROJECT_SOURCE_DIR}/tools/package)
set(_gen ${PROJECT_BINARY_DIR}/package)
set(CMAKE_INSTALL_DEFAULT_DIRECTORY_PERMISSIONS OWNER_READ OWNER_WRITE OWNER_EXECUTE GROUP_READ GROUP_EXECUTE
    WORLD_READ WORLD_EXECUTE)

# Manual pages from each program's true --help and --version (help2man), and the Debian changelog.
set(_man_files "")
function(legcal_man target section description)
  set(out ${_gen}/man/${target}.${section}.gz)
  set(extra ${ARGN})
  add_custom_command(
    OUTPUT ${out}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${_gen}/man
    COMMAND ${_pkg}/make_man.sh ${out} ${section} $<TARGET_FILE:${target}> "${description}" ${extra}
    DEPENDS ${target} ${_pkg}/make_man.sh ${extra}
    COMMENT "Manual page ${target}(${section}) from ${target} --help"
    VERBATIM)
  set(_man_files ${_man_files} ${out} PARENT_SCOPE)
endfunction()
legcal_man(legcal 1 "lever-arm calibration of IMU training pants" ${PROJECT_SOURCE_DIR}/host/cli/dist/legcal.h2m)
legcal_man(legcald 8 "the legcal host daemon: finds, calibrates and configures training-pants hubs"
           ${PROJECT_SOURCE_DIR}/host/daemon/dist/legcald.h2m ${PROJECT_SOURCE_DIR}/host/daemon/README.md)
legcal_man(legcal-lab 1 "the legcal lab: simulator, evaluation, benchmarks and dataset readers")
legcal_man(legcal-hub-sim 1 "the legcal hub firmware as a host process on a simulated wearer")
legcal_man(legcal-hub-linux 1 "the legcal hub firmware on a Linux hub (SocketCAN, USB gadget, uhid)")

string(TIMESTAMP LEGCAL_PACKAGE_DATE "%a, %d %b %Y %H:%M:%S +0000" UTC)
configure_file(${_pkg}/debian/changelog.in ${_gen}/changelog @ONLY)
add_custom_command(
  OUTPUT ${_gen}/changelog.gz
  COMMAND gzip -9nc ${_gen}/changelog > ${_gen}/changelog.gz
  DEPENDS ${_gen}/changelog
  VERBATIM)
add_custom_target(legcal_package_files DEPENDS ${_man_files} ${_gen}/changelog.gz)
add_dependencies(legcal_package_files legcal legcald legcal-lab legcal-hub-sim legcal-hub-linux)

# Package legcal.
install(TARGETS legcal legcald RUNTIME DESTINATION bin COMPONENT legcal)
install(FILES host/daemon/dist/legcald.conf DESTINATION /etc/legcal COMPONENT legcal)
install(FILES host/daemon/dist/legcald.service DESTINATION lib/systemd/system COMPONENT legcal)
install(FILES host/daemon/dist/70-legcal.rules DESTINATION lib/udev/rules.d COMPONENT legcal)
install(FILES host/cli/dist/legcal.bash-completion DESTINATION share/bash-completion/completions RENAME legcal
        COMPONENT legcal)
install(FILES ${_gen}/man/legcal.1.gz DESTINATION share/man/man1 COMPONENT legcal)
install(FILES ${_gen}/man/legcald.8.gz DESTINATION share/man/man8 COMPONENT legcal)
install(FILES host/daemon/README.md DESTINATION share/doc/legcal RENAME legcald.md COMPONENT legcal)
# Package legcal-lab.
install(TARGETS legcal-lab legcal-hub-sim legcal-hub-linux RUNTIME DESTINATION bin COMPONENT lab)
install(FILES ${_gen}/man/legcal-lab.1.gz ${_gen}/man/legcal-hub-sim.1.gz ${_gen}/man/legcal-hub-linux.1.gz
        DESTINATION share/man/man1 COMPONENT lab)
foreach(c IN ITEMS legcal lab)
  set(doc legcal)
  if(c STREQUAL "lab")
    set(doc legcal-lab)
  endif()
  install(FILES ${_pkg}/debian/copyright ${_gen}/changelog.gz DESTINATION share/doc/${doc} COMPONENT ${c})
endforeach()

set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME legcal)
set(CPACK_PACKAGE_VENDOR "legcal")
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_STRIP_FILES ON)
set(CPACK_COMPONENTS_ALL legcal lab)
set(CPACK_DEB_COMPONENT_INSTALL ON)
set(CPACK_PACKAGE_DIRECTORY ${_gen})
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_MAINTAINER "${LEGCAL_PACKAGE_MAINTAINER}")
set(CPACK_DEBIAN_PACKAGE_SECTION science)
set(CPACK_DEBIAN_PACKAGE_PRIORITY optional)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION ON)
set(CPACK_DEBIAN_LEGCAL_PACKAGE_NAME legcal)
set(CPACK_DEBIAN_LEGCAL_PACKAGE_DEPENDS adduser)
set(CPACK_DEBIAN_LEGCAL_PACKAGE_CONTROL_EXTRA ${_pkg}/debian/conffiles ${_pkg}/debian/postinst ${_pkg}/debian/prerm
    ${_pkg}/debian/postrm)
# Each description's first line is the package's synopsis (the empty summary keeps CPack from prepending the
# project's description to both).
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "")
string(CONCAT CPACK_COMPONENT_LEGCAL_DESCRIPTION
       "lever-arm calibration of IMU training pants: legcal CLI and legcald service\n"
       "legcald finds the hubs of smart training pants (three IMUs: pelvis, thigh,\n"
       "shank) on USB-HID and SocketCAN, estimates each suit's lever arms (the IMUs'\n"
       "positions relative to the hip and knee joint centres) from half a minute of\n"
       "movement, pushes them to the hub and verifies them by read-back. legcal is\n"
       "its command-line client and the offline calibration tool.")
set(CPACK_DEBIAN_LAB_PACKAGE_NAME legcal-lab)
string(CONCAT CPACK_COMPONENT_LAB_DESCRIPTION
       "legcal lab: simulator, evaluation, simulated and Linux hub firmware\n"
       "legcal-lab simulates suits, reproduces the paper's experiments and reads\n"
       "public datasets; legcal-hub-sim runs the hub firmware on emulated IMUs worn\n"
       "by a simulated person and serves it on a local socket that legcald picks up;\n"
       "legcal-hub-linux runs it on a Linux hub over SocketCAN, a USB gadget or uhid.")
include(CPack)
