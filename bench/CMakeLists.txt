# Google Benchmark programs; results and commands in bench/RESULTS.md.
add_executable(bench_core bench_core.cpp)
target_link_libraries(bench_core PRIVATE deformservo::core benchmark::benchmark)
deformservo_strict(bench_core)

add_executable(bench_transport bench_transport.cpp)
target_link_libraries(bench_transport PRIVATE deformservo::transport benchmark::benchmark
                      Threads::Threads)
deformservo_strict(bench_transport)

# Image codecs as the alternative to raw images on udpm (OpenCV's imgcodecs, bench only).
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
add_executable(bench_image_codec bench_image_codec.cpp)
target_link_libraries(bench_image_codec PRIVATE opencv_core opencv_imgproc opencv_imgcodecs
                      benchmark::benchmark)
deformservo_strict(bench_image_codec)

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
add_executable(bench_plant plant_bench.cpp)
target_link_libraries(bench_plant PRIVATE deformservo::plant deformservo::camera deformservo::runner
                      benchmark::benchmark)
target_compile_definitions(bench_plant PRIVATE DEFORMSERVO_SCENE_DIR="${PROJECT_SOURCE_DIR}/scenes")
deformservo_strict(bench_plant)

# Run outputs: per-tick cost of the summary accumulator and the CSV trace row.
add_executable(bench_outputs bench_outputs.cpp)
target_link_libraries(bench_outputs PRIVATE deformservo::experiment benchmark::benchmark)
deformservo_strict(bench_outputs)
# System: the multi-process loop at 250 Hz beside raw LCM carrying the same traffic and 4-hop rings.
add_executable(bench_system bench_system.cpp)
target_link_libraries(bench_system PRIVATE deformservo::system benchmark::benchmark Threads::Threads)
target_compile_definitions(bench_system PRIVATE
  DEFORMSERVO_BIN_DIR="$<TARGET_FILE_DIR:deformservo-sim>")
add_dependencies(bench_system deformservo-track deformservo-estimate deformservo-command)
deformservo_strict(bench_system)
