# The paper's mathematics: Eigen is the only dependency (docs/architecture.md, "Layers").
add_library(deformservo_core
  adaptive.cpp
  affine_estimator.cpp
  analytic_plant.cpp
  analytic_scenes.cpp
  analytic_servo_plant.cpp
  broyden.cpp
  camera.cpp
  controllers.cpp
  estimator.cpp
  feature.cpp
  feature_registry.cpp
  filter.cpp
  flow_estimator.cpp
  geometry.cpp
  loops.cpp
  paper_setups.cpp
  registry.cpp
  pseudo_inverse.cpp)
add_library(deformservo::core ALIAS deformservo_core)
set_target_properties(deformservo_core PROPERTIES EXPORT_NAME core POSITION_INDEPENDENT_CODE ON)
target_include_directories(deformservo_core PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(deformservo_core PUBLIC Eigen3::Eigen)
target_compile_features(deformservo_core PUBLIC cxx_std_17)
deformservo_strict(deformservo_core)
