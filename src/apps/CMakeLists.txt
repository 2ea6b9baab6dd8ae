add_executable(deformservo deformservo_main.cpp multiprocess.cpp progress.cpp)
target_link_libraries(deformservo PRIVATE deformservo::runner deformservo::system_experiment
                      deformservo::view)
# Where the experiment files and the plot tools are in the source tree (an installed copy
# looks in ../share/deformservo first).
target_compile_definitions(deformservo PRIVATE
  DEFORMSERVO_SOURCE_CONFIG_DIR="${PROJECT_SOURCE_DIR}/config"
  DEFORMSERVO_SOURCE_TOOLS_DIR="${PROJECT_SOURCE_DIR}/tools"
  DEFORMSERVO_DEFAULT_PYTHON="${DEFORMSERVO_PLOT_PYTHON}")
deformservo_strict(deformservo)

# The system: the four process mains, the launcher and the embedded runner (thin: flags,
# wiring, run loop; the components live in deformservo::system).
foreach(_proc sim track estimate command launch embedded replay)
  add_executable(deformservo-${_proc} ${_proc}_main.cpp)
  target_link_libraries(deformservo-${_proc} PRIVATE deformservo::system_experiment)
  deformservo_strict(deformservo-${_proc})
endforeach()
# Each process's run, in its own file: its main only parses the flags and calls it.
foreach(_proc sim track estimate command)
  target_sources(deformservo-${_proc} PRIVATE ${_proc}_process.cpp)
endforeach()

# One argument parser (CLI11) for every program, each with --help and --version.
foreach(_prog deformservo deformservo-sim deformservo-track deformservo-estimate
        deformservo-command deformservo-launch deformservo-embedded deformservo-replay)
  target_link_libraries(${_prog} PRIVATE CLI11::CLI11)
  target_compile_definitions(${_prog} PRIVATE DEFORMSERVO_VERSION="${PROJECT_VERSION}")
endforeach()

# `deformservo run` from an install: the binary, the experiment files with the scenes they
# name (same relative layout), and the plot tools.
include(GNUInstallDirs)
install(TARGETS deformservo RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY ${PROJECT_SOURCE_DIR}/config ${PROJECT_SOURCE_DIR}/scenes
        DESTINATION ${CMAKE_INSTALL_DATADIR}/deformservo)
install(PROGRAMS ${PROJECT_SOURCE_DIR}/tools/plot_run.py ${PROJECT_SOURCE_DIR}/tools/plot_compare.py
                 ${PROJECT_SOURCE_DIR}/tools/sweep.py
        DESTINATION ${CMAKE_INSTALL_DATADIR}/deformservo/tools)
install(FILES ${PROJECT_SOURCE_DIR}/tools/lcm_types.py
        DESTINATION ${CMAKE_INSTALL_DATADIR}/deformservo/tools)
target_link_libraries(deformservo-replay PRIVATE nlohmann_json::nlohmann_json)
