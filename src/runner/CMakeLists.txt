# Experiment files, what a run is built from (builders), targets, output directories,
# comparisons, the mesh and twist studies: every layer below the components.
add_library(deformservo_runner experiment.cpp builders.cpp runner.cpp child_process.cpp
            mesh_study.cpp twist_study.cpp)
add_library(deformservo::runner ALIAS deformservo_runner)
set_target_properties(deformservo_runner PROPERTIES EXPORT_NAME runner POSITION_INDEPENDENT_CODE ON)
target_link_libraries(deformservo_runner PUBLIC deformservo::core deformservo::config
                      deformservo::experiment deformservo::plant deformservo::robot
                      deformservo::camera deformservo::tracking deformservo::transport
                      opencv_videoio)
target_link_libraries(deformservo_runner PRIVATE nlohmann_json::nlohmann_json)
deformservo_strict(deformservo_runner)
