# `cmake --install` into a temporary prefix and an outside project built against it, as LCM's
# CI does: find_package(deformservo REQUIRED) and the namespaced targets must work as installed.
set(_consumer_flags "")
if(DEFORMSERVO_SANITIZE)
  set(_consumer_flags "-fsanitize=address,undefined")
endif()
add_test(NAME install.outside_consumer
  COMMAND ${CMAKE_COMMAND}
    -DBUILD_DIR=${PROJECT_BINARY_DIR}
    -DSOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR}/consumer
    -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/consumer
    -DBUILD_TYPE=${CMAKE_BUILD_TYPE}
    -DCXX_FLAGS=${_consumer_flags}
    -P ${CMAKE_CURRENT_SOURCE_DIR}/run_consumer.cmake)
set_tests_properties(install.outside_consumer PROPERTIES
  LABELS install TIMEOUT 600 PASS_REGULAR_EXPRESSION "installed deformservo run ok")
