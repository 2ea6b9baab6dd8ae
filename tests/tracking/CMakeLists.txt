# Rendered sequences come from the camera layer (tests only: tracking itself needs no renderer).
deformservo_add_gtest(test_tracking SOURCES tracking_test.cpp
                      LIBS deformservo::tracking deformservo::camera)
# Algorithm 1 through the arm, the rendered camera and the KLT tracker.
deformservo_add_gtest(test_robot_camera_loop SOURCES closed_loop_test.cpp
                      LIBS deformservo::tracking deformservo::camera deformservo::robot)
