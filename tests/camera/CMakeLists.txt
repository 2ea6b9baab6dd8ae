deformservo_add_gtest(test_camera SOURCES camera_test.cpp
                      LIBS deformservo::camera opencv_calib3d)
# ViSP is linked by this test only: the camera layer itself depends on core and OpenCV.
deformservo_add_gtest(test_camera_visp SOURCES visp_projection_test.cpp
                      LIBS deformservo::camera visp_core)
