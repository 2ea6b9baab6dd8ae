# The ViSP extension against the core and against vpServo.
deformservo_add_gtest(test_visp
  SOURCES features_test.cpp servo_test.cpp display_test.cpp closed_loop_test.cpp
  LIBS deformservo::visp)
