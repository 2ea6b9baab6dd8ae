# The Bullet soft-body plant (docs/architecture.md, "Layers": core + Bullet; scenes come from config).
add_library(deformservo_plant oracle_worker.cpp recycling_pool.cpp soft_body_plant.cpp soft_body_servo_plant.cpp tet_mesh.cpp)
add_library(deformservo::plant ALIAS deformservo_plant)
set_target_properties(deformservo_plant PROPERTIES EXPORT_NAME plant POSITION_INDEPENDENT_CODE ON)
target_include_directories(deformservo_plant PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
find_package(Threads REQUIRED)
target_link_libraries(deformservo_plant PUBLIC deformservo::core deformservo::config
                      PRIVATE Deformservo::BulletDeps Threads::Threads)
deformservo_strict(deformservo_plant)
# GCC's middle end flags Bullet's inlined btAlignedObjectArray::resize of TetraScratch (header
# code, outside our control) as maybe-uninitialized; only this file instantiates it.
set_source_files_properties(soft_body_plant.cpp PROPERTIES COMPILE_OPTIONS "-Wno-maybe-uninitialized;-O3")
