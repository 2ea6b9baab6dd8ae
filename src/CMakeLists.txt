add_subdirectory(core)
add_subdirectory(config)
add_subdirectory(plant)
add_subdirectory(apps)
