# GoogleTest suites, one executable per module, plus integration tests.
# deformservo_add_gtest(<name> SOURCES <files...> LIBS <targets...>)
function(deformservo_add_gtest name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} deformservo_test_support GTest::gtest_main)
  deformservo_strict(${name})
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS ${name})
endfunction()

add_subdirectory(support)
add_subdirectory(core)
add_subdirectory(config)
add_subdirectory(plant)
