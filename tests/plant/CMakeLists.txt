# Bullet plant suites. The stability suite runs 10 s of motion per scene by default; the same
# source with 60 s is test_plant_long, labelled `long` (ctest -L long; CI runs it, ctest -LE long
# skips it).
set(_scene_dir DEFORMSERVO_SCENE_DIR="${PROJECT_SOURCE_DIR}/scenes")
deformservo_add_gtest(test_plant SOURCES plant_test.cpp pool_test.cpp LIBS deformservo::plant)
target_compile_definitions(test_plant PRIVATE ${_scene_dir})
deformservo_add_gtest(test_plant_servo SOURCES servo_test.cpp LIBS deformservo::plant)
target_compile_definitions(test_plant_servo PRIVATE ${_scene_dir})
deformservo_add_gtest(test_plant_stability SOURCES stability_test.cpp LIBS deformservo::plant)
target_compile_definitions(test_plant_stability PRIVATE ${_scene_dir})

add_executable(test_plant_long stability_test.cpp)
target_link_libraries(test_plant_long PRIVATE deformservo::plant deformservo_test_support
                      GTest::gtest_main)
target_compile_definitions(test_plant_long PRIVATE ${_scene_dir}
                           DEFORMSERVO_STABILITY_SECONDS=60.0)
deformservo_strict(test_plant_long)
add_test(NAME plant_long_60s COMMAND test_plant_long)
set_tests_properties(plant_long_60s PROPERTIES LABELS long TIMEOUT 1800)

# The KLT tracker on rendered images of the Bullet scenes (object, tool and markers).
deformservo_add_gtest(test_tracking_scenes SOURCES tracking_scenes_test.cpp
                      LIBS deformservo::plant deformservo::camera deformservo::tracking
                      deformservo::runner opencv_imgcodecs)
target_compile_definitions(test_tracking_scenes PRIVATE ${_scene_dir})
