# Marker trackers on camera images (KLT) and the ideal tracker: core + OpenCV.
add_library(deformservo_tracking ideal_tracker.cpp klt_tracker.cpp factory.cpp)
add_library(deformservo::tracking ALIAS deformservo_tracking)
set_target_properties(deformservo_tracking PROPERTIES EXPORT_NAME tracking POSITION_INDEPENDENT_CODE ON)
target_include_directories(deformservo_tracking SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})
target_link_libraries(deformservo_tracking PUBLIC deformservo::core opencv_core opencv_imgproc
                      opencv_video)
deformservo_strict(deformservo_tracking)
