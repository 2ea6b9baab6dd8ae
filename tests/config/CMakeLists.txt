# Strict YAML layer and scene files.
deformservo_add_gtest(test_config SOURCES yaml_test.cpp scene_test.cpp LIBS deformservo::config)
target_compile_definitions(test_config PRIVATE
  DEFORMSERVO_SCENE_DIR="${PROJECT_SOURCE_DIR}/scenes")
