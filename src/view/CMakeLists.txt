# The live view of a run (deformservo run --view): ViSP's X display and vpPlot, OpenCV for the
# frames and the screenshots. Apart from the ViSP extension so that its users need no GUI.
find_package(OpenMP REQUIRED COMPONENTS CXX)
add_library(deformservo_view live_view.cpp)
add_library(deformservo::view ALIAS deformservo_view)
set_target_properties(deformservo_view PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_include_directories(deformservo_view PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>)
target_include_directories(deformservo_view SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS}
                           "$<BUILD_INTERFACE:${VISP_INCLUDE_DIRS}>")
target_link_libraries(deformservo_view PUBLIC deformservo::core opencv_core)
target_link_libraries(deformservo_view PRIVATE visp_core visp_gui opencv_imgproc opencv_imgcodecs
                      OpenMP::OpenMP_CXX)
deformservo_strict(deformservo_view)
