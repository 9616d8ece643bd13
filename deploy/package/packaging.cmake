# Install layout and the Debian package.
#   cmake --install build/ci --prefix /opt/r3pm --component runtime
#   (cd build/ci && cpack -G DEB)     ->  build/ci/r3pm_<version>_amd64.deb
# Component "runtime" is what a factory host runs: r3pm-server, r3pm-client, r3pm,
# the bundled data in share/r3pm and the systemd unit. Component "tools" adds
# r3pm-bench and r3pm-train (they need the benchmark data and libtorch).

install(FILES ${R3PM_SOURCE_DIR}/models/r3pm-default.r3w ${R3PM_SOURCE_DIR}/models/MODEL_CARD.md
              ${R3PM_SOURCE_DIR}/models/README.md
        DESTINATION ${R3PM_DATA_INSTALL_DIR}/models COMPONENT runtime)
install(DIRECTORY ${R3PM_SOURCE_DIR}/models/cad/ DESTINATION ${R3PM_DATA_INSTALL_DIR}/cad COMPONENT runtime)
install(DIRECTORY ${R3PM_SOURCE_DIR}/models/samples/ DESTINATION ${R3PM_DATA_INSTALL_DIR}/samples
        COMPONENT runtime)
install(FILES ${CMAKE_CURRENT_LIST_DIR}/r3pm-server.service
        DESTINATION lib/systemd/system COMPONENT runtime)  # not LIBDIR: no multiarch here
install(FILES ${R3PM_SOURCE_DIR}/README.md ${R3PM_SOURCE_DIR}/deploy/SECURITY.md
        DESTINATION ${CMAKE_INSTALL_DOCDIR} COMPONENT runtime)

set(R3PM_PACKAGE_CONTACT "R3PM maintainers <r3pm@localhost>" CACHE STRING
    "Maintainer field of the Debian package")
set(CPACK_PACKAGE_NAME r3pm)
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGE_CONTACT ${R3PM_PACKAGE_CONTACT})
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "real-time registration of 3D scans of parts to their CAD models (gRPC)")
string(CONCAT CPACK_PACKAGE_DESCRIPTION
       "r3pm-server aligns sparse, noisy, partial scans of industrial parts to their CAD models and "
       "answers with the rigid transform, fitness, inlier RMSE, Chamfer distance and a verdict, over "
       "gRPC. With r3pm-client (health checks, smoke tests, load) and the offline tool r3pm.")
# Only the runtime component, whatever else this build tree has.
set(CPACK_INSTALL_CMAKE_PROJECTS "${CMAKE_BINARY_DIR};r3pm;runtime;/")
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_GENERATOR DEB)
set(CPACK_STRIP_FILES ON)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SECTION science)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)  # Depends: from the binaries' own shared libraries
set(CPACK_DEBIAN_PACKAGE_CONTROL_EXTRA
    ${CMAKE_CURRENT_LIST_DIR}/postinst ${CMAKE_CURRENT_LIST_DIR}/prerm ${CMAKE_CURRENT_LIST_DIR}/postrm)
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION ON)
include(CPack)
