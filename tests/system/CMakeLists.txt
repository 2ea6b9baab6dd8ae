# The loop components, the embedded runner, the processes and the launcher; the components
# built from experiment files against the experiment runner (runSingle).
deformservo_add_gtest(test_system SOURCES embedded_test.cpp experiment_test.cpp
                      LIBS deformservo::system deformservo::system_experiment)
target_compile_definitions(test_system PRIVATE
                           DEFORMSERVO_CONFIG_DIR="${PROJECT_SOURCE_DIR}/config")

# Multi-process runs over udpm on loopback, one port per test (exit 77 = no multicast route).
set(_mp ${CMAKE_CURRENT_SOURCE_DIR}/multiprocess_test.py)
set(_port 7801)
foreach(_case same-trajectory kill-command kill-sim launcher-failure realtime)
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
