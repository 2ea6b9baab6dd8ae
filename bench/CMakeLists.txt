# Google Benchmark programs; results and commands in bench/RESULTS.md.
add_executable(bench_core bench_core.cpp)
target_link_libraries(bench_core PRIVATE deformservo::core benchmark::benchmark)
deformservo_strict(bench_core)
