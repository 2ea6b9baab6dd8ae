add_subdirectory(core)
add_subdirectory(apps)
add_subdirectory(visp)
