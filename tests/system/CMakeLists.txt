# The loop components, the embedded runner, the processes and the launcher.
deformservo_add_gtest(test_system SOURCES embedded_test.cpp LIBS deformservo::system)
