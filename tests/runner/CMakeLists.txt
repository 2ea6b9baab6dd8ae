# Experiment files and the embedded experiment runner.
deformservo_add_gtest(test_runner SOURCES experiment_test.cpp runner_test.cpp child_process_test.cpp
                      LIBS deformservo::runner)
target_compile_definitions(test_runner PRIVATE
  DEFORMSERVO_CONFIG_DIR="${PROJECT_SOURCE_DIR}/config"
  DEFORMSERVO_SCENE_DIR="${PROJECT_SOURCE_DIR}/scenes")
# The mesh study refines the beam to 3321 nodes: its own suite (with the twist study), so it
# runs beside the others.
deformservo_add_gtest(test_mesh_study SOURCES mesh_study_test.cpp twist_study_test.cpp
                      LIBS deformservo::runner)
target_compile_definitions(test_mesh_study PRIVATE
  DEFORMSERVO_CONFIG_DIR="${PROJECT_SOURCE_DIR}/config")

# `deformservo run` on every experiment file of config/, as a user runs it. The control
# experiments must converge; the video and plots are left to the default experiment's test,
# which checks every output. The feed-forward comparison runs a shortened path.
set(_cli ${DEFORMSERVO_PLOT_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/check_cli.py
    $<TARGET_FILE:deformservo>)
set(_out ${CMAKE_CURRENT_BINARY_DIR}/runs)
# --force: the build tree keeps the outputs of the last ctest run.
set(_lean --quiet --force --set outputs.video=false --set outputs.plots=false)
foreach(_exp beam_curvature_angle beam_curvature_angle_analytic foam_three_angles
        foam_three_angles_analytic point_adaptive)
  add_test(NAME runner_cli_${_exp}
    COMMAND ${_cli} 0 --converged ${_out}/${_exp} --summary-is-trace ${_out}/${_exp} --
            run ${PROJECT_SOURCE_DIR}/config/${_exp}.yaml --out ${_out}/${_exp} ${_lean})
endforeach()
add_test(NAME runner_cli_point_laws_comparison
  COMMAND ${_cli} 0 --converged ${_out}/laws/adaptive --converged ${_out}/laws/dynamic
          --converged ${_out}/laws/static --files ${_out}/laws summary.md summary.csv
          --summary-is-trace ${_out}/laws/adaptive --summary-is-trace ${_out}/laws/dynamic
          --summary-is-trace ${_out}/laws/static --
          run ${PROJECT_SOURCE_DIR}/config/point_laws_comparison.yaml --out ${_out}/laws ${_lean})
add_test(NAME runner_cli_point_estimators_comparison
  COMMAND ${_cli} 0 --files ${_out}/estimators summary.md summary.csv
          error_norm_compare.png flow_compare.png --files ${_out}/estimators/affine
          summary.json trace.csv run.lcmlog flow.png --
          run ${PROJECT_SOURCE_DIR}/config/point_estimators_comparison.yaml
          --out ${_out}/estimators --quiet --force --set outputs.video=false --set duration=8)
# The default experiment with every output, as the README's run command produces it.
add_test(NAME runner_cli_default
  COMMAND ${_cli} 0 --converged ${_out}/default --summary-is-trace ${_out}/default
          --stdout "converged"
          --files ${_out}/default experiment.yaml summary.json trace.csv run.lcmlog video.avi error.png
          error_norm.png image_trajectory.png ee_position.png velocity.png flow.png --
          run --out ${_out}/default --force)
# The run's LCM log is readable by Python's lcm with the generated types (plot_run.py).
add_test(NAME runner_cli_log_plots
  COMMAND ${DEFORMSERVO_PLOT_PYTHON} ${CMAKE_SOURCE_DIR}/tests/experiment/check_plots.py 6
          ${PROJECT_SOURCE_DIR}/tools/plot_run.py ${_out}/point_adaptive/run.lcmlog
          --lcmtypes ${DEFORMSERVO_LCMTYPES_PYTHONPATH} --out ${_out}/point_adaptive/from_log)
set_tests_properties(runner_cli_log_plots PROPERTIES DEPENDS runner_cli_point_adaptive)

# Bad input exits with 2 and names the file, line and key; a failed run exits with 1.
set(_bad ${CMAKE_CURRENT_BINARY_DIR}/bad.yaml)
file(WRITE ${_bad} "name: bad\nscene: ${PROJECT_SOURCE_DIR}/scenes/point.yaml\n")
file(APPEND ${_bad} "plant: analytic\nduration: 5\nsmall_val: 1\ncolour: red\n")
add_test(NAME runner_cli_unknown_key
  COMMAND ${_cli} 2 --stderr "bad.yaml:6: colour: unknown key" -- run ${_bad})
add_test(NAME runner_cli_bad_override
  COMMAND ${_cli} 2 --stderr "controller.Ky" --stderr "override" --
          run ${PROJECT_SOURCE_DIR}/config/default.yaml --set controller.Ky=-1)
add_test(NAME runner_cli_missing_file
  COMMAND ${_cli} 2 --stderr "nowhere.yaml" -- run nowhere.yaml)
add_test(NAME runner_cli_unknown_option
  COMMAND ${_cli} 2 --stderr "not expected: --fast" --stderr "--help" -- run --fast)

# Every program has --help (usage on stdout, exit 0), --version and exit 2 on a bad flag.
foreach(_prog deformservo deformservo-sim deformservo-track deformservo-estimate
        deformservo-command deformservo-launch deformservo-embedded deformservo-replay)
  set(_p ${DEFORMSERVO_PLOT_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/check_cli.py $<TARGET_FILE:${_prog}>)
  add_test(NAME cli_${_prog}_help COMMAND ${_p} 0 --stdout "Usage: ${_prog}" -- --help)
  add_test(NAME cli_${_prog}_version
    COMMAND ${_p} 0 --stdout "${_prog} ${PROJECT_VERSION}" -- --version)
  set(_args --bogus 1)
  if(_prog STREQUAL "deformservo")
    set(_args run --bogus 1)
  elseif(_prog STREQUAL "deformservo-replay")
    set(_args --in ${CMAKE_CURRENT_SOURCE_DIR}/CMakeLists.txt --bogus 1)
  endif()
  add_test(NAME cli_${_prog}_bad_flag
    COMMAND ${_p} 2 --stderr "${_prog}: " --stderr "--bogus" -- ${_args})
endforeach()
add_test(NAME cli_deformservo_run_help
  COMMAND ${_cli} 0 --stdout "Usage: deformservo run" --stdout "--multiprocess" -- run --help)
add_test(NAME cli_deformservo_sweep_help
  COMMAND ${_cli} 0 --stdout "usage: deformservo sweep" -- sweep --help)
# Progress (not a terminal: a line per tenth): the servo phase's way from |dy(0)| to small_val,
# and the time left bounded by the duration (25 s of servo after 6 s of exploration here).
add_test(NAME runner_cli_progress_servo_way
  COMMAND ${_cli} 0 --stderr "servo  |dy| = 0.8058 -> 0.005      0 %" --stderr "  50 %  t ="
          --stderr "at most   39.9 s left" --stderr "done   |dy| = 0.004982 -> 0.005  100 %"
          --stderr "at most    0.0 s left" --
          run ${PROJECT_SOURCE_DIR}/config/beam_curvature_angle_analytic.yaml
          --out ${_out}/progress_way --force --set outputs.plots=false --set outputs.video=false
          --set outputs.oracle_period=0)
add_test(NAME cli_deformservo_lcm_url_needs_multiprocess
  COMMAND ${_cli} 2 --stderr "--lcm-url requires --multiprocess" -- run --lcm-url memq://)
# One meaning of exit codes: a URL that LCM has no provider for, or one that joins no processes,
# is bad input (exit 2, at once, naming the cause), for the launcher, a process and the runner.
set(_launch ${DEFORMSERVO_PLOT_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/check_cli.py
    $<TARGET_FILE:deformservo-launch>)
add_test(NAME cli_launch_unknown_lcm_provider
  COMMAND ${_launch} 2 --stderr "'bogus://x' is no LCM URL" --stderr "udpm://" --
          --scene point --lcm-url bogus://x)
add_test(NAME cli_launch_memq_joins_no_processes
  COMMAND ${_launch} 2 --stderr "joins no processes" --stderr "memq:// is the bus of one process"
          -- --scene point --lcm-url memq://)
add_test(NAME cli_sim_file_url_joins_no_processes
  COMMAND ${DEFORMSERVO_PLOT_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/check_cli.py
          $<TARGET_FILE:deformservo-sim> 2 --stderr "file:// reads or writes a log" --
          --scene point --lcm-url file:///tmp/x.lcmlog)
add_test(NAME cli_deformservo_run_memq_joins_no_processes
  COMMAND ${_cli} 2 --stderr "--lcm-url: 'memq://' joins no processes" --
          run --multiprocess --lcm-url memq://)
set_tests_properties(cli_launch_unknown_lcm_provider cli_launch_memq_joins_no_processes
  cli_sim_file_url_joins_no_processes cli_deformservo_run_memq_joins_no_processes
  PROPERTIES TIMEOUT 20)
# A run that does not converge is a failed run, exit 1, for deformservo-embedded as for
# deformservo run (and deformservo-launch: tests/system/multiprocess_test.py, realtime).
add_test(NAME cli_embedded_not_converged_is_1
  COMMAND ${DEFORMSERVO_PLOT_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/check_cli.py
          $<TARGET_FILE:deformservo-embedded> 1 --stdout "converged 0" --
          --scene point --duration 0.2)
# The mesh study: one level of the beam (no change to judge: exit 0), and its input errors.
add_test(NAME runner_cli_mesh_study
  COMMAND ${_cli} 0 --stdout "| 1 | 3 x 3 x 11 = 99 | 200 |" --files ${_out}/mesh_study study.json --
          mesh-study ${PROJECT_SOURCE_DIR}/config/beam_curvature_angle.yaml --levels 1
          --oracle-max-settle 75 --json ${_out}/mesh_study/study.json)
file(MAKE_DIRECTORY ${_out}/mesh_study)
add_test(NAME cli_deformservo_mesh_study_needs_bullet
  COMMAND ${_cli} 2 --stderr "needs plant: bullet" --
          mesh-study ${PROJECT_SOURCE_DIR}/config/beam_curvature_angle_analytic.yaml)
add_test(NAME cli_deformservo_mesh_study_levels_increase
  COMMAND ${_cli} 2 --stderr "--levels" --stderr "increasing" --
          mesh-study ${PROJECT_SOURCE_DIR}/config/beam_curvature_angle.yaml --levels 2,1)
# The twist study: one target of the beam (its table and JSON), and its input errors.
add_test(NAME runner_cli_twist_study
  COMMAND ${_cli} 0 --stdout "| translation and rotation (h x 6) | 1 |"
          --files ${_out}/twist_study twist.json --
          twist-study ${PROJECT_SOURCE_DIR}/config/beam_curvature_angle.yaml --targets 1
          --points 1 --json ${_out}/twist_study/twist.json)
file(MAKE_DIRECTORY ${_out}/twist_study)
add_test(NAME cli_deformservo_twist_study_needs_bullet
  COMMAND ${_cli} 2 --stderr "needs plant: bullet" --
          twist-study ${PROJECT_SOURCE_DIR}/config/beam_curvature_angle_analytic.yaml)
add_test(NAME cli_deformservo_twist_study_lever_positive
  COMMAND ${_cli} 2 --stderr "--lever" --stderr "positive" --
          twist-study ${PROJECT_SOURCE_DIR}/config/beam_curvature_angle.yaml --lever 0)
add_test(NAME cli_process_bad_value_names_the_flag
  COMMAND ${DEFORMSERVO_PLOT_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/check_cli.py
          $<TARGET_FILE:deformservo-sim> 2 --stderr "--period" --stderr "4ms" -- --period 4ms)
add_test(NAME cli_process_set_needs_experiment
  COMMAND ${DEFORMSERVO_PLOT_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/check_cli.py
          $<TARGET_FILE:deformservo-command> 2 --stderr "--set requires --experiment" --
          --set controller.Ky=5)
add_test(NAME runner_cli_failed_run
  COMMAND ${_cli} 1 --stdout "NO" --summary-is-trace ${_out}/failed --
          run ${PROJECT_SOURCE_DIR}/config/beam_curvature_angle_analytic.yaml
          --out ${_out}/failed --force --set outputs.video=false --set outputs.plots=false
          --set duration=1)
# An output that is a symlink is refused before the run, exit 2.
file(MAKE_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/symlinked_out)
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/symlink_target.txt "keep\n")
file(CREATE_LINK ${CMAKE_CURRENT_BINARY_DIR}/symlink_target.txt
     ${CMAKE_CURRENT_BINARY_DIR}/symlinked_out/summary.json SYMBOLIC)
add_test(NAME runner_cli_symlinked_output
  COMMAND ${_cli} 2 --stderr "summary.json: is a symlink" --
          run ${PROJECT_SOURCE_DIR}/config/point_adaptive.yaml
          --out ${CMAKE_CURRENT_BINARY_DIR}/symlinked_out --quiet)
# --quiet still says that a run failed, and why.
add_test(NAME runner_cli_failed_run_quiet
  COMMAND ${_cli} 1 --stderr "beam_curvature_angle_analytic: FAILED: |dy| = " --stderr "threshold" --
          run ${PROJECT_SOURCE_DIR}/config/beam_curvature_angle_analytic.yaml
          --out ${_out}/failed_quiet --quiet --force --set outputs.video=false --set outputs.plots=false
          --set duration=1)
add_test(NAME runner_cli_comparison_header
  COMMAND ${_cli} 1 --stdout "comparison of 3 members by controller" --
          run ${PROJECT_SOURCE_DIR}/config/point_laws_comparison.yaml --out ${_out}/laws_header
          --force --set outputs.video=false --set outputs.plots=false --set duration=0.5)
add_test(NAME runner_cli_check
  COMMAND ${_cli} 0 --stdout "comparison of 3 members" --
          check ${PROJECT_SOURCE_DIR}/config/point_laws_comparison.yaml)
add_test(NAME runner_cli_progress
  COMMAND ${_cli} 0 --stderr "done" --stderr "servo  |dy| = 0." --stdout "results in" --
          run ${PROJECT_SOURCE_DIR}/config/foam_three_angles_analytic.yaml
          --out ${_out}/progress --force --set outputs.video=false --set outputs.plots=false)
# A named --out holding an earlier run's outputs is refused before the run (exit 2, nothing
# removed) unless --force.
file(MAKE_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/earlier_out)
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/earlier_out/error.png "an earlier run's\n")
add_test(NAME runner_cli_earlier_outputs_refused
  COMMAND ${_cli} 2 --stderr "holds the outputs of an earlier run (error.png)"
          --stderr "--force" --files ${CMAKE_CURRENT_BINARY_DIR}/earlier_out error.png --
          run ${PROJECT_SOURCE_DIR}/config/point_adaptive.yaml
          --out ${CMAKE_CURRENT_BINARY_DIR}/earlier_out --quiet)

# `check` refuses what the run would refuse before its first tick (each used to pass check and
# fail in the run, or exit 1 without naming the key): a given y* that is the start, an arm
# that cannot reach the start, an overlong scene path, a gain that overflows the estimate.
set(_min "name: min\nscene: ${PROJECT_SOURCE_DIR}/scenes/beam.yaml\nduration: 0.5\nfeatures:\n  - {type: angle, markers: [0, 2], reference: vertical}\ncontroller:\n  law: dynamic\n")
string(REPEAT "s" 300 _long)
set(_checks
  "y_star|small_val: 10\nestimator: {type: perspective}\ntarget: {y_star: [0.3]}|target.y_star: the target changes the features by"
  "tx60|small_val: 0.005\nestimator: {type: perspective}\ntarget: {displacement: [0, 0.06, 0.02]}\nrobot: {arm: tx60, base_offset: [10, 0, 0]}|robot.base_offset: the TX-60 cannot reach the start"
  "gamma|small_val: 0.005\ntarget: {displacement: [0, 0.06, 0.02]}\nestimator: {type: perspective, gamma: [1e300, 1e300]}|estimator.gamma: expected gains of at most 1e6"
  "long_scene|small_val: 0.005\nestimator: {type: perspective}\ntarget: {displacement: [0, 0.06, 0.02]}\nscene: ${_long}.yaml|scene: no such scene file")
foreach(_c IN LISTS _checks)
  string(REPLACE "|" ";" _parts "${_c}")
  list(GET _parts 0 _name)
  list(GET _parts 1 _extra)
  list(GET _parts 2 _want)
  set(_text "${_min}${_extra}\n")
  if(_name STREQUAL "long_scene")
    string(REPLACE "scene: ${PROJECT_SOURCE_DIR}/scenes/beam.yaml\n" "" _text "${_text}")
  endif()
  file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/check_${_name}.yaml "${_text}")
  add_test(NAME runner_cli_check_refuses_${_name}
    COMMAND ${_cli} 2 --stderr "${_want}" -- check ${CMAKE_CURRENT_BINARY_DIR}/check_${_name}.yaml)
endforeach()

# The live view under Xvfb (tools/install-deps.sh installs it): screenshots of its windows,
# embedded and on the processes (with KLT, so with camera frames on the bus).
find_program(DEFORMSERVO_XVFB_RUN xvfb-run)
if(NOT DEFORMSERVO_XVFB_RUN)
  message(WARNING "no xvfb-run (tools/install-deps.sh installs xvfb): the live view is not tested")
else()
set(_view ${DEFORMSERVO_XVFB_RUN} -a -s "-screen 0 1600x1000x24" ${DEFORMSERVO_PLOT_PYTHON}
    ${CMAKE_CURRENT_SOURCE_DIR}/check_view.py $<TARGET_FILE:deformservo>)
add_test(NAME runner_view_embedded
  COMMAND ${_view} ${PROJECT_SOURCE_DIR}/config/beam_curvature_angle_analytic.yaml
          ${_out}/view_embedded --set duration=5 --set outputs.plots=false)
add_test(NAME runner_view_multiprocess
  COMMAND ${_view} ${PROJECT_SOURCE_DIR}/config/default.yaml ${_out}/view_multiprocess
          --camera-image --multiprocess --set duration=1 --set controller.exploration.period=0.5
          --set outputs.plots=false --set outputs.video=false)
set_tests_properties(runner_view_embedded runner_view_multiprocess PROPERTIES
  TIMEOUT 300 RUN_SERIAL TRUE)
endif()

# Ctrl-C and SIGTERM to an embedded run: exit 130 within a second, the log and trace whole.
foreach(_sig SIGINT SIGTERM)
  add_test(NAME runner_interrupt_embedded_${_sig}
    COMMAND ${DEFORMSERVO_PLOT_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/check_interrupt.py
            $<TARGET_FILE:deformservo> ${PROJECT_SOURCE_DIR}/config/foam_three_angles.yaml
            ${_out}/interrupt_${_sig} ${_sig} --set duration=60 --set outputs.plots=false
            --set outputs.video=false --set outputs.oracle_period=0)
  set_tests_properties(runner_interrupt_embedded_${_sig} PROPERTIES TIMEOUT 300)
endforeach()
