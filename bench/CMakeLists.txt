# Google Benchmark programs; results and commands in bench/RESULTS.md.

# Camera: rendering time per 640 x 480 frame.
add_executable(bench_camera bench_camera.cpp)
target_link_libraries(bench_camera PRIVATE deformservo::camera benchmark::benchmark)
deformservo_strict(bench_camera)

# Tracking: time per 640 x 480 frame (frames rendered by the camera layer before timing).
add_executable(bench_tracking bench_tracking.cpp)
target_link_libraries(bench_tracking PRIVATE deformservo::tracking deformservo::camera
                      benchmark::benchmark)
deformservo_strict(bench_tracking)

# Robot: per-tick cost of the resolver and the simulated arm.
add_executable(bench_robot bench_robot.cpp)
target_link_libraries(bench_robot PRIVATE deformservo::robot benchmark::benchmark)
deformservo_strict(bench_robot)
