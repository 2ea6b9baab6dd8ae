# Strict YAML configuration and scene files (docs/architecture.md, "Layers"); experiment files
# are read by the runner.
add_library(deformservo_config scene.cpp yaml.cpp)
add_library(deformservo::config ALIAS deformservo_config)
set_target_properties(deformservo_config PROPERTIES EXPORT_NAME config POSITION_INDEPENDENT_CODE ON)
target_include_directories(deformservo_config PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(deformservo_config PUBLIC deformservo::core yaml-cpp)
deformservo_strict(deformservo_config)
