# The four loop components (sim, track, estimate, command), their configuration and the
# embedded runner: core + robot + camera + tracking, and transport for the messages and logs.
add_library(deformservo_system config.cpp components.cpp embedded.cpp recorder.cpp replay.cpp
            image_log.cpp)
add_library(deformservo::system ALIAS deformservo_system)
set_target_properties(deformservo_system PROPERTIES EXPORT_NAME system POSITION_INDEPENDENT_CODE ON)
target_link_libraries(deformservo_system PUBLIC deformservo::core deformservo::robot
                      deformservo::camera deformservo::tracking deformservo::transport)
target_link_libraries(deformservo_system PRIVATE CLI11::CLI11 opencv_imgcodecs)
deformservo_strict(deformservo_system)

# The components built from an experiment file, and a run's log turned into the experiment
# outputs: system + runner (the runner itself does not depend on the system).
add_library(deformservo_system_experiment experiment.cpp replay_experiment.cpp run.cpp)
add_library(deformservo::system_experiment ALIAS deformservo_system_experiment)
set_target_properties(deformservo_system_experiment PROPERTIES EXPORT_NAME system_experiment
                      POSITION_INDEPENDENT_CODE ON)
target_link_libraries(deformservo_system_experiment PUBLIC deformservo_system deformservo_runner)
deformservo_strict(deformservo_system_experiment)
