# Transport layer: core + LCM (docs/architecture.md, "Layers"). Message <-> value translation and
# the bus (LCM udpm/memq, log recording and replay).
add_library(deformservo_transport
  bus.cpp
  translation.cpp
  wire_check.cpp)
add_library(deformservo::transport ALIAS deformservo_transport)
set_target_properties(deformservo_transport PROPERTIES EXPORT_NAME transport
                      POSITION_INDEPENDENT_CODE ON)
target_include_directories(deformservo_transport PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(deformservo_transport PUBLIC deformservo::core deformservo::lcmtypes)
deformservo_strict(deformservo_transport)
