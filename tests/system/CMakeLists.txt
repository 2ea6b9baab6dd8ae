# The loop components, the embedded runners, the processes and the launcher; the components
# built from experiment files and `deformservo run` over them (runExperiment).
deformservo_add_gtest(test_system SOURCES embedded_test.cpp experiment_test.cpp image_log_test.cpp
                      run_test.cpp
                      LIBS deformservo::system deformservo::system_experiment opencv_imgcodecs)
target_compile_definitions(test_system PRIVATE
                           DEFORMSERVO_CONFIG_DIR="${PROJECT_SOURCE_DIR}/config")

# Multi-process runs over udpm on loopback, one port per test (exit 77 = no multicast route).
set(_mp ${CMAKE_CURRENT_SOURCE_DIR}/multiprocess_test.py)
set(_port 7801)
foreach(_case same-trajectory kill-command kill-sim launcher-failure realtime heartbeat
        interrupt-run kill-track-realtime kill-estimate-realtime kill-command-realtime
        kill-track-lockstep kill-estimate-lockstep stall forged stop-track-realtime
        stop-estimate-realtime stop-command-realtime term-track-realtime term-estimate-realtime
        term-command-realtime term-command-lockstep)
  add_test(NAME system_multiprocess_${_case}
    COMMAND ${CMAKE_COMMAND} -E env PYTHONPATH=${DEFORMSERVO_LCMTYPES_PYTHONPATH}
            ${DEFORMSERVO_PYTHON} ${_mp} $<TARGET_FILE_DIR:deformservo-sim> ${_port} ${_case})
  set_tests_properties(system_multiprocess_${_case} PROPERTIES
    SKIP_RETURN_CODE 77 TIMEOUT 300 LABELS test_system RUN_SERIAL TRUE)
  math(EXPR _port "${_port} + 1")
endforeach()

# An embedded run's log decodes with the generated Python types.
set(_log ${CMAKE_CURRENT_BINARY_DIR}/embedded_run.lcmlog)
add_test(NAME system_embedded_log
  COMMAND deformservo-embedded --scene point --duration 20 --log ${_log})
set_tests_properties(system_embedded_log PROPERTIES
  FIXTURES_SETUP embedded_log LABELS test_system)
add_test(NAME system_embedded_log_decodes
  COMMAND ${CMAKE_COMMAND} -E env PYTHONPATH=${DEFORMSERVO_LCMTYPES_PYTHONPATH}
          ${DEFORMSERVO_PYTHON} ${_mp} $<TARGET_FILE_DIR:deformservo-sim> 0 decode ${_log})
set_tests_properties(system_embedded_log_decodes PROPERTIES
  FIXTURES_REQUIRED embedded_log LABELS test_system)

# Experiment files on the processes (deformservo-launch --experiment, deformservo run
# --multiprocess) against the embedded runner, over udpm on loopback, one port per test.
set(_xmp ${CMAKE_CURRENT_SOURCE_DIR}/experiment_multiprocess_test.py)
set(_xmp_cases
  "same-trajectory-bullet|same-trajectory|foam_three_angles.yaml|duration=1|controller.exploration.period=0.5"
  "same-trajectory-converges|same-trajectory|beam_curvature_angle_analytic.yaml|duration=30"
  "end-to-end|end-to-end|beam_curvature_angle_analytic.yaml|duration=30"
  "end-to-end-bullet|end-to-end|foam_three_angles.yaml|duration=0.5|controller.exploration.period=0.5"
  "same-trajectory-adaptive|same-trajectory|point_adaptive.yaml|duration=5|plant=analytic"
  "end-to-end-adaptive|end-to-end|point_adaptive.yaml|duration=1"
  "same-trajectory-feedforward|same-trajectory|point_estimators_comparison.yaml|no-compare|duration=1|controller.exploration.period=0.5|estimator.type=affine"
  "comparison|comparison|point_laws_comparison.yaml|duration=2|plant=analytic|target.displacement=[0,0.03,0.02]"
  "concurrent|concurrent|beam_curvature_angle_analytic.yaml|duration=3"
  "report|report|beam_curvature_angle_analytic.yaml|duration=30"
  "realtime|realtime|beam_curvature_angle_analytic.yaml|duration=30"
  "log-size|log-size|default.yaml|duration=1|controller.exploration.period=0.5")
set(_port 7841)
foreach(_case IN LISTS _xmp_cases)
  string(REPLACE "|" ";" _args "${_case}")
  list(POP_FRONT _args _name _what _file)
  add_test(NAME system_experiment_multiprocess_${_name}
    COMMAND ${CMAKE_COMMAND} -E env PYTHONPATH=${DEFORMSERVO_LCMTYPES_PYTHONPATH}
            DEFORMSERVO_PYTHON=${DEFORMSERVO_PLOT_PYTHON}
            ${DEFORMSERVO_PYTHON} ${_xmp} $<TARGET_FILE_DIR:deformservo> ${PROJECT_SOURCE_DIR}/config
            ${_port} ${_what} ${_file} ${_args})
  set_tests_properties(system_experiment_multiprocess_${_name} PROPERTIES
    SKIP_RETURN_CODE 77 TIMEOUT 600 LABELS test_system RUN_SERIAL TRUE)
  math(EXPR _port "${_port} + 1")
endforeach()

# The bus fuzzer (tools/fuzz-bus.py) against a four-process run, lockstep and realtime: 300
# malformed and forged messages on each of the ten channels; the run must end normally (exit
# 0 or 1 without a FAILED: line), eq 2 hold in every ROBOT_STATE and the drops be reported. One port per test (exit
# 77 = no multicast route); a fixed seed, so that a failure's messages can be sent again.
set(_fuzz ${PROJECT_SOURCE_DIR}/tools/fuzz-bus.py)
set(_port 7831)
foreach(_mode lockstep realtime)
  add_test(NAME fuzz-bus-${_mode}
    COMMAND ${CMAKE_COMMAND} -E env PYTHONPATH=${DEFORMSERVO_LCMTYPES_PYTHONPATH}
            ${DEFORMSERVO_PYTHON} ${_fuzz} --bin-dir $<TARGET_FILE_DIR:deformservo-sim>
            --port ${_port} --mode ${_mode} --per-channel 300 --seed 1)
  set_tests_properties(fuzz-bus-${_mode} PROPERTIES
    SKIP_RETURN_CODE 77 TIMEOUT 300 LABELS test_system RUN_SERIAL TRUE)
  math(EXPR _port "${_port} + 1")
endforeach()
