# The ViSP extension against the core and against vpServo.
deformservo_add_gtest(test_visp
  SOURCES features_test.cpp servo_test.cpp display_test.cpp closed_loop_test.cpp
  LIBS deformservo::visp)

# The short example in each public class comment, compiled and run as written.
find_package(Python3 REQUIRED COMPONENTS Interpreter)
foreach(_header IN ITEMS feature_marker_point feature_line_angle feature_curvature
                         deformation_servo raster_display)
  set(_src ${CMAKE_CURRENT_BINARY_DIR}/doc_example_${_header}.cpp)
  set(_hpp ${PROJECT_SOURCE_DIR}/include/deformservo/visp/${_header}.hpp)
  add_custom_command(OUTPUT ${_src}
    COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/extract_example.py ${_hpp} ${_src}
    DEPENDS ${_hpp} ${CMAKE_CURRENT_SOURCE_DIR}/extract_example.py
    COMMENT "Extracting the class-comment example of ${_header}.hpp")
  add_executable(doc_example_${_header} ${_src})
  target_link_libraries(doc_example_${_header} PRIVATE deformservo::visp)
  deformservo_strict(doc_example_${_header})
  add_test(NAME doc_example.${_header} COMMAND doc_example_${_header})
  set_tests_properties(doc_example.${_header} PROPERTIES LABELS doc_examples)
endforeach()
