# Pinhole camera with distortion and the synthetic image renderer: core + OpenCV (no OpenGL).
add_library(deformservo_camera pinhole_camera.cpp renderer.cpp overlay.cpp)
add_library(deformservo::camera ALIAS deformservo_camera)
set_target_properties(deformservo_camera PROPERTIES EXPORT_NAME camera POSITION_INDEPENDENT_CODE ON)
target_include_directories(deformservo_camera SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})
target_link_libraries(deformservo_camera PUBLIC deformservo::core opencv_core opencv_imgproc)
deformservo_strict(deformservo_camera)
