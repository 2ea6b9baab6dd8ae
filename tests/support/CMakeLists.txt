add_library(deformservo_test_support STATIC alloc_counter.cpp seeded.cpp test_dir.cpp)
target_include_directories(deformservo_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(deformservo_test_support PUBLIC deformservo::core GTest::gtest)
deformservo_strict(deformservo_test_support)

deformservo_add_gtest(test_support SOURCES support_test.cpp)
