# deformservo sweep on short analytic runs: determinism, resume, strict sweep files, the
# statistics and plots, and the Dask backend on a local cluster (exit 77 = no dask).
foreach(_case determinism resume errors stats dask multiprocess)
  add_test(NAME sweep_${_case}
    COMMAND ${DEFORMSERVO_PLOT_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/check_sweep.py
            $<TARGET_FILE:deformservo> ${PROJECT_SOURCE_DIR}/config
            ${CMAKE_CURRENT_BINARY_DIR}/${_case} ${_case})
  set_tests_properties(sweep_${_case} PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 900
                       LABELS test_sweep)
endforeach()
