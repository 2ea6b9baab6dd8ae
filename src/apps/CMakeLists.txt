add_executable(deformservo deformservo_main.cpp)
target_link_libraries(deformservo PRIVATE deformservo::core)
deformservo_strict(deformservo)

# The system: the four process mains, the launcher and the embedded runner (thin: flags,
# wiring, run loop; the components live in deformservo::system).
foreach(_proc sim track estimate command launch embedded replay)
  add_executable(deformservo-${_proc} ${_proc}_main.cpp)
  target_link_libraries(deformservo-${_proc} PRIVATE deformservo::system)
  deformservo_strict(deformservo-${_proc})
endforeach()
