# Short programs a ViSP user would copy; each is built and run by ctest.
add_executable(tutorial_visp_marker_servo tutorial_visp_marker_servo.cpp)
target_link_libraries(tutorial_visp_marker_servo PRIVATE deformservo::visp)
deformservo_strict(tutorial_visp_marker_servo)
if(DEFORMSERVO_BUILD_TESTS)
  add_test(NAME example.tutorial_visp_marker_servo COMMAND tutorial_visp_marker_servo)
  set_tests_properties(example.tutorial_visp_marker_servo PROPERTIES
    LABELS examples PASS_REGULAR_EXPRESSION "reached the target")
endif()
