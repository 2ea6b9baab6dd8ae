add_subdirectory(core)
add_subdirectory(transport)
add_subdirectory(apps)
add_subdirectory(visp)
