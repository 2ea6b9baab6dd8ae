# Run outputs: summaries and tables against hand-computed values, traces, and the plots drawn
# from real closed-loop traces.
deformservo_add_gtest(test_experiment SOURCES summary_test.cpp trace_test.cpp
                      LIBS deformservo::experiment nlohmann_json::nlohmann_json)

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

# Plots of the closed-loop traces (Debian's python3 with matplotlib, Agg backend).
set(_plot ${DEFORMSERVO_PLOT_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/check_plots.py)
add_test(NAME experiment_plot_run_point
  COMMAND ${_plot} 6 ${PROJECT_SOURCE_DIR}/tools/plot_run.py ${_runs}/compare/adaptive
          --out ${_runs}/plots/adaptive)
add_test(NAME experiment_plot_run_beam
  COMMAND ${_plot} 6 ${PROJECT_SOURCE_DIR}/tools/plot_run.py ${_runs}/beam/trace.csv
          --phase all --out ${_runs}/plots/beam)
add_test(NAME experiment_plot_compare
  COMMAND ${_plot} 3 ${PROJECT_SOURCE_DIR}/tools/plot_compare.py --out ${_runs}/plots/compare
          ${_runs}/compare/adaptive ${_runs}/compare/dynamic ${_runs}/compare/static)
set_tests_properties(experiment_plot_run_point experiment_plot_run_beam experiment_plot_compare
  PROPERTIES FIXTURES_REQUIRED sample_runs LABELS test_experiment)
# The checks themselves: a blank PNG and a file that is not a trace are rejected.
add_test(NAME experiment_plot_checks_fail_on_bad_input
  COMMAND ${_plot} --self-test ${PROJECT_SOURCE_DIR}/tools/plot_run.py ${_runs}/self-test)
set_tests_properties(experiment_plot_checks_fail_on_bad_input PROPERTIES
  FIXTURES_REQUIRED sample_runs LABELS test_experiment)
# plot_run.py reading an LCM log of the run's channels (the generated Python types and the
# venv's lcm, found as plot_run.py finds them).
add_test(NAME experiment_plot_run_lcm_log
  COMMAND ${DEFORMSERVO_PLOT_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/check_lcm_input.py
          ${PROJECT_SOURCE_DIR}/tools ${_runs}/compare/dynamic/trace.csv
          ${DEFORMSERVO_LCMTYPES_PYTHONPATH} ${_runs}/plots/lcm)
set_tests_properties(experiment_plot_run_lcm_log PROPERTIES
  FIXTURES_REQUIRED sample_runs LABELS test_experiment)

# A whole run recorded on video (camera layer + core; the experiment library is not needed).
deformservo_add_gtest(test_experiment_video SOURCES video_run_test.cpp
                      LIBS deformservo::camera opencv_videoio)
