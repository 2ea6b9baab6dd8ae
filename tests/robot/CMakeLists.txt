deformservo_add_gtest(test_robot SOURCES kinematics_test.cpp resolver_test.cpp
                      LIBS deformservo::robot)
