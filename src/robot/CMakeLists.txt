# TX-60 kinematics, the velocity resolver and the simulated arm: core (Eigen) only.
add_library(deformservo_robot kinematics.cpp resolver.cpp arm.cpp)
add_library(deformservo::robot ALIAS deformservo_robot)
set_target_properties(deformservo_robot PROPERTIES EXPORT_NAME robot POSITION_INDEPENDENT_CODE ON)
target_link_libraries(deformservo_robot PUBLIC deformservo::core)
deformservo_strict(deformservo_robot)
