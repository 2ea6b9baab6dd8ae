# Rendered sequences come from the camera layer (tests only: tracking itself needs no renderer).
deformservo_add_gtest(test_tracking SOURCES tracking_test.cpp
                      LIBS deformservo::tracking deformservo::camera)
