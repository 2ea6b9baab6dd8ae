# Installs the build tree into a temporary prefix, then configures, builds and runs the outside
# consumer project against it. -D: BUILD_DIR, SOURCE_DIR (the consumer), WORK_DIR, BUILD_TYPE,
# CXX_FLAGS (e.g. the sanitizer flags the installed static libraries need).
file(REMOVE_RECURSE "${WORK_DIR}")
set(prefix "${WORK_DIR}/prefix")
execute_process(COMMAND "${CMAKE_COMMAND}" --install "${BUILD_DIR}" --prefix "${prefix}"
                OUTPUT_QUIET COMMAND_ERROR_IS_FATAL ANY)
execute_process(COMMAND "${CMAKE_COMMAND}" -S "${SOURCE_DIR}" -B "${WORK_DIR}/build"
                        "-DCMAKE_PREFIX_PATH=${prefix}" "-DCMAKE_BUILD_TYPE=${BUILD_TYPE}"
                        "-DCMAKE_CXX_FLAGS=${CXX_FLAGS}" "-DCMAKE_EXE_LINKER_FLAGS=${CXX_FLAGS}"
                COMMAND_ERROR_IS_FATAL ANY)
execute_process(COMMAND "${CMAKE_COMMAND}" --build "${WORK_DIR}/build" COMMAND_ERROR_IS_FATAL ANY)
execute_process(COMMAND "${WORK_DIR}/build/consumer" COMMAND_ERROR_IS_FATAL ANY)
# The installed program finds the installed experiment files, scenes and plot tools.
set(ds "${prefix}/bin/deformservo")
set(cfg "${prefix}/share/deformservo/config")
execute_process(COMMAND "${ds}" check "${cfg}/point_laws_comparison.yaml" COMMAND_ERROR_IS_FATAL ANY)
execute_process(COMMAND "${ds}" run "${cfg}/beam_curvature_angle_analytic.yaml" --quiet
                        --out "${WORK_DIR}/run" --set outputs.video=false
                COMMAND_ERROR_IS_FATAL ANY)
foreach(f summary.json trace.csv run.lcmlog error.png)
  if(NOT EXISTS "${WORK_DIR}/run/${f}")
    message(FATAL_ERROR "the installed deformservo run did not write ${f}")
  endif()
endforeach()
message(STATUS "installed deformservo run ok")
