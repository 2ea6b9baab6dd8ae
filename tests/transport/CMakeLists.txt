# Transport: translation pairs, buses, undecodable messages, logs (also read from Python),
# udpm on loopback, and the channel list in docs/channels.md.
deformservo_add_gtest(test_transport
  SOURCES translation_test.cpp bus_test.cpp wire_test.cpp channels_doc_test.cpp
  LIBS deformservo::transport)
target_compile_definitions(test_transport PRIVATE
  DEFORMSERVO_CHANNELS_DOC="${PROJECT_SOURCE_DIR}/docs/channels.md")

add_executable(write_sample_log write_sample_log.cpp)
target_include_directories(write_sample_log PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(write_sample_log PRIVATE deformservo::transport)
deformservo_strict(write_sample_log)

set(_log ${CMAKE_CURRENT_BINARY_DIR}/sample.lcmlog)
add_test(NAME transport_write_sample_log COMMAND write_sample_log ${_log})
set_tests_properties(transport_write_sample_log PROPERTIES
  FIXTURES_SETUP sample_log LABELS test_transport)
add_test(NAME transport_python_reads_log
  COMMAND ${CMAKE_COMMAND} -E env PYTHONPATH=${DEFORMSERVO_LCMTYPES_PYTHONPATH}
          ${DEFORMSERVO_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/read_log.py ${_log})
set_tests_properties(transport_python_reads_log PROPERTIES
  FIXTURES_REQUIRED sample_log LABELS test_transport)

set(_faults ${CMAKE_CURRENT_BINARY_DIR}/faults.lcmlog)
add_test(NAME transport_write_faults_log COMMAND write_sample_log --faults ${_faults})
set_tests_properties(transport_write_faults_log PROPERTIES
  FIXTURES_SETUP faults_log LABELS test_transport)
add_test(NAME transport_log_summary
  COMMAND ${CMAKE_COMMAND} -E env PYTHONPATH=${DEFORMSERVO_LCMTYPES_PYTHONPATH}
          ${DEFORMSERVO_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/check_log_summary.py
          ${PROJECT_SOURCE_DIR}/tools/log-summary.py ${_faults})
set_tests_properties(transport_log_summary PROPERTIES
  FIXTURES_REQUIRED faults_log LABELS test_transport)
# As the README shows it: the script itself, the system's python3, no PYTHONPATH.
add_test(NAME transport_log_summary_as_in_readme
  COMMAND ${CMAKE_COMMAND} -E env --unset=PYTHONPATH ${PROJECT_SOURCE_DIR}/tools/log-summary.py
          ${_faults})
set_tests_properties(transport_log_summary_as_in_readme PROPERTIES
  FIXTURES_REQUIRED faults_log LABELS test_transport
  PASS_REGULAR_EXPRESSION "FEATURE_POINTS +feature_points_t +3" FAIL_REGULAR_EXPRESSION "log-summary: ")
