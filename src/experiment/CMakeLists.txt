# Turning runs into results: summaries, comparison tables, per-tick traces. Core only.
add_library(deformservo_experiment run_summary.cpp trace_writer.cpp)
add_library(deformservo::experiment ALIAS deformservo_experiment)
set_target_properties(deformservo_experiment PROPERTIES EXPORT_NAME experiment
                      POSITION_INDEPENDENT_CODE ON)
target_link_libraries(deformservo_experiment PUBLIC deformservo::core)
target_link_libraries(deformservo_experiment PRIVATE nlohmann_json::nlohmann_json)
deformservo_strict(deformservo_experiment)
