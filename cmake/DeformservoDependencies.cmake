# Finds every third-party package deformservo builds against (all from Debian's packages,
# installed by tools/install-deps.sh). Each layer links only what docs/architecture.md lists.

find_package(Eigen3 3.3 REQUIRED NO_MODULE)

# ViSP's config resets CMAKE_CXX_STANDARD and appends -fopenmp to the global flags; keep our
# own settings and let only targets that link ViSP pick up OpenMP.
set(_deformservo_saved_cxx_flags "${CMAKE_CXX_FLAGS}")
find_package(VISP REQUIRED COMPONENTS visp_core visp_vs visp_visual_features visp_robot visp_gui)
set(CMAKE_CXX_FLAGS "${_deformservo_saved_cxx_flags}")
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)

find_package(OpenCV REQUIRED COMPONENTS core imgcodecs imgproc video videoio calib3d)

# Bullet's Debian config gives include and library dirs relative to BULLET_ROOT_DIR.
find_package(Bullet REQUIRED CONFIG)
if(NOT TARGET deformservo_bullet_deps)
  add_library(deformservo_bullet_deps INTERFACE)
  set(_bullet_incs "")
  foreach(_d IN LISTS BULLET_INCLUDE_DIRS)
    if(IS_ABSOLUTE "${_d}")
      list(APPEND _bullet_incs "${_d}")
    else()
      list(APPEND _bullet_incs "${BULLET_ROOT_DIR}/${_d}")
    endif()
  endforeach()
  target_include_directories(deformservo_bullet_deps SYSTEM INTERFACE ${_bullet_incs})
  # BULLET_LIBRARIES names BulletInverseDynamics, which Debian's libbullet-dev does not ship:
  # link the single-precision libraries that exist, by full path.
  set(_bullet_libs "")
  foreach(_l IN LISTS BULLET_LIBRARIES)
    find_library(_bullet_lib_${_l} NAMES ${_l}
                 HINTS "${BULLET_ROOT_DIR}/${BULLET_LIBRARY_DIRS}" NO_CACHE)
    if(_bullet_lib_${_l})
      list(APPEND _bullet_libs "${_bullet_lib_${_l}}")
    endif()
  endforeach()
  target_link_libraries(deformservo_bullet_deps INTERFACE ${_bullet_libs})
  add_library(Deformservo::BulletDeps ALIAS deformservo_bullet_deps)
endif()

find_package(PkgConfig REQUIRED)
pkg_check_modules(LCM REQUIRED IMPORTED_TARGET lcm)
find_program(LCM_GEN_EXECUTABLE lcm-gen REQUIRED)

find_package(yaml-cpp REQUIRED)
# Command lines (every program's flags, --help, --version) and the summary's JSON.
find_package(CLI11 CONFIG REQUIRED)
find_package(nlohmann_json 3 CONFIG REQUIRED)
find_package(Threads REQUIRED)

if(DEFORMSERVO_BUILD_TESTS)
  find_package(GTest REQUIRED)
  include(GoogleTest)
endif()
if(DEFORMSERVO_BUILD_BENCH)
  find_package(benchmark REQUIRED)
endif()

# Python 3 with the lcm module, for the generated Python types and tools/ (Debian has no
# python3-lcm; tools/install-deps.sh puts PyPI's lcm into /opt/deformservo/venv, a venv so
# that the wheel's own lcm-gen and lcm-logger do not shadow Debian's on the PATH).
if(EXISTS /opt/deformservo/venv/bin/python3)
  set(_deformservo_python /opt/deformservo/venv/bin/python3)
else()
  find_package(Python3 COMPONENTS Interpreter REQUIRED)
  set(_deformservo_python ${Python3_EXECUTABLE})
endif()
set(DEFORMSERVO_PYTHON ${_deformservo_python} CACHE FILEPATH "Python 3 that can import lcm")
execute_process(COMMAND ${DEFORMSERVO_PYTHON} -c "import lcm"
                RESULT_VARIABLE _deformservo_py_lcm OUTPUT_QUIET ERROR_QUIET)
if(NOT _deformservo_py_lcm EQUAL 0)
  message(WARNING "deformservo: ${DEFORMSERVO_PYTHON} cannot import lcm; run "
                  "tools/install-deps.sh (the Python log test will fail until then)")
endif()

# tools/plot_*.py need matplotlib: Debian's python3 has it (python3-matplotlib), the lcm venv
# above does not see system packages.
find_program(DEFORMSERVO_PLOT_PYTHON python3 HINTS /usr/bin DOC "Python 3 with matplotlib")
execute_process(COMMAND ${DEFORMSERVO_PLOT_PYTHON} -c "import matplotlib, numpy"
                RESULT_VARIABLE _deformservo_py_mpl OUTPUT_QUIET ERROR_QUIET)
if(NOT _deformservo_py_mpl EQUAL 0)
  message(WARNING "deformservo: ${DEFORMSERVO_PLOT_PYTHON} cannot import matplotlib and numpy; "
                  "run tools/install-deps.sh (the plot tests will fail until then)")
endif()
