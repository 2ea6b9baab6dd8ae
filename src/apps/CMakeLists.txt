add_executable(deformservo deformservo_main.cpp)
target_link_libraries(deformservo PRIVATE deformservo::core)
deformservo_strict(deformservo)
