# The ViSP extension: deformation features as vpBasicFeature subclasses and a vpServo set-up
# (docs/architecture.md: core + ViSP).
find_package(OpenMP REQUIRED COMPONENTS CXX)

add_library(deformservo_visp
  deformation_feature.cpp
  deformation_servo.cpp
  features.cpp
  raster_display.cpp)
add_library(deformservo::visp ALIAS deformservo_visp)
set_target_properties(deformservo_visp PROPERTIES EXPORT_NAME visp POSITION_INDEPENDENT_CODE ON)
target_include_directories(deformservo_visp PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
# ViSP's headers live in the multiarch include dir; SYSTEM keeps their warnings out of ours.
target_include_directories(deformservo_visp SYSTEM PUBLIC "$<BUILD_INTERFACE:${VISP_INCLUDE_DIRS}>")
# ViSP was built with OpenMP (VISP_HAVE_OPENMP): some of its headers use it.
target_link_libraries(deformservo_visp PUBLIC
  deformservo::core visp_core visp_visual_features visp_vs OpenMP::OpenMP_CXX)
deformservo_strict(deformservo_visp)
