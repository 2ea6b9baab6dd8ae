# Run outputs: summaries and tables against hand-computed values, and traces.
deformservo_add_gtest(test_experiment SOURCES summary_test.cpp trace_test.cpp
                      LIBS deformservo::experiment)

add_executable(write_sample_runs write_sample_runs.cpp)
target_include_directories(write_sample_runs PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(write_sample_runs PRIVATE deformservo::experiment)
deformservo_strict(write_sample_runs)

set(_runs ${CMAKE_CURRENT_BINARY_DIR}/sample_runs)
add_test(NAME experiment_write_sample_runs
  COMMAND write_sample_runs ${_runs})
set_tests_properties(experiment_write_sample_runs PROPERTIES
  FIXTURES_SETUP sample_runs LABELS test_experiment)
add_test(NAME experiment_summary_json
  COMMAND ${DEFORMSERVO_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/check_summary.py ${_runs})
set_tests_properties(experiment_summary_json PROPERTIES
  FIXTURES_REQUIRED sample_runs LABELS test_experiment)

