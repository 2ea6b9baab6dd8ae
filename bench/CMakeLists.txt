# Google Benchmark programs; results and commands in bench/RESULTS.md.
add_executable(bench_plant plant_bench.cpp)
target_link_libraries(bench_plant PRIVATE deformservo::plant benchmark::benchmark)
target_compile_definitions(bench_plant PRIVATE DEFORMSERVO_SCENE_DIR="${PROJECT_SOURCE_DIR}/scenes")
deformservo_strict(bench_plant)
