# Validation benchmarks (docs/scenarios.md has the figures):
#   validate_bench  10 s of the 16-state model with the firmware at 1 kHz;
#                   1000-run Monte Carlo of recovery-45deg x {pd, pid, lqr}
#                   on two threads including the report.
add_executable(validate_bench ${CMAKE_CURRENT_SOURCE_DIR}/validate_bench.cpp)
target_link_libraries(validate_bench PRIVATE hoverlab_validate benchmark::benchmark hoverlab_warnings)
target_compile_definitions(validate_bench PRIVATE HOVERLAB_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
