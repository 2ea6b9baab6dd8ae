add_subdirectory(core)
add_subdirectory(robot)
add_subdirectory(camera)
add_subdirectory(apps)
