# Core library suites: each checks the paper's mathematics against independent truth.
deformservo_add_gtest(test_core_features SOURCES features_test.cpp LIBS deformservo::core)
deformservo_add_gtest(test_core_model SOURCES model_test.cpp LIBS deformservo::core)
deformservo_add_gtest(test_core_estimation SOURCES estimation_test.cpp LIBS deformservo::core)
deformservo_add_gtest(test_core_control SOURCES control_test.cpp LIBS deformservo::core)
deformservo_add_gtest(test_core_servo SOURCES servo_test.cpp LIBS deformservo::core)

# The core must build without ViSP, Bullet, OpenCV or LCM: no such header may appear in it.
add_test(NAME core_includes_only_eigen
  COMMAND ${CMAKE_COMMAND} -DROOT=${PROJECT_SOURCE_DIR} -P ${CMAKE_CURRENT_SOURCE_DIR}/check_core_includes.cmake)
