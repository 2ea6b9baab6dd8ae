# `cmake --install` rules: headers, libraries and the deformservo CMake package (namespaced
# targets deformservo::core, deformservo::visp; config in cmake/deformservoConfig.cmake.in).
include(CMakePackageConfigHelpers)

set(DEFORMSERVO_INSTALL_CMAKEDIR ${CMAKE_INSTALL_LIBDIR}/cmake/deformservo)

install(DIRECTORY ${PROJECT_SOURCE_DIR}/include/deformservo
        DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})

# One export set per component, so that a core-only consumer does not need ViSP.
foreach(_component IN ITEMS Core Visp)
  string(TOLOWER ${_component} _lower)
  install(TARGETS deformservo_${_lower} EXPORT deformservo${_component}Targets
          ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
          LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
          RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  install(EXPORT deformservo${_component}Targets NAMESPACE deformservo::
          DESTINATION ${DEFORMSERVO_INSTALL_CMAKEDIR})
endforeach()

configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/deformservoConfig.cmake.in
  ${PROJECT_BINARY_DIR}/deformservoConfig.cmake
  INSTALL_DESTINATION ${DEFORMSERVO_INSTALL_CMAKEDIR})
write_basic_package_version_file(${PROJECT_BINARY_DIR}/deformservoConfigVersion.cmake
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/deformservoConfig.cmake
              ${PROJECT_BINARY_DIR}/deformservoConfigVersion.cmake
        DESTINATION ${DEFORMSERVO_INSTALL_CMAKEDIR})
