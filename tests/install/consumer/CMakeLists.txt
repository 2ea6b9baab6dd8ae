# An outside project built against an installed deformservo (see ../CMakeLists.txt).
cmake_minimum_required(VERSION 3.22)
project(deformservo_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

# The core alone needs neither ViSP nor OpenMP.
find_package(deformservo 0.1 REQUIRED COMPONENTS core)
if(NOT TARGET deformservo::core OR TARGET deformservo::visp)
  message(FATAL_ERROR "COMPONENTS core must define deformservo::core only")
endif()
find_package(deformservo 0.1 REQUIRED)
if(NOT CMAKE_CXX_STANDARD EQUAL 17 OR CMAKE_CXX_FLAGS MATCHES "fopenmp")
  message(FATAL_ERROR "find_package(deformservo) changed the caller's C++ settings")
endif()

add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE deformservo::visp deformservo::core)
