deformservo_add_gtest(test_camera SOURCES camera_test.cpp
                      LIBS deformservo::camera opencv_calib3d)
# Sensor noise statistics of flat frames.
deformservo_add_gtest(test_camera_noise SOURCES noise_test.cpp LIBS deformservo::camera)
# ViSP is linked by this test only: the camera layer itself depends on core and OpenCV.
deformservo_add_gtest(test_camera_visp SOURCES visp_projection_test.cpp
                      LIBS deformservo::camera visp_core)
# The experiment video: written, read back with cv::VideoCapture (MJPG .avi, H.264 and mp4v .mp4).
deformservo_add_gtest(test_camera_video SOURCES video_test.cpp
                      LIBS deformservo::camera opencv_videoio)
