# Fuzz target for the bench-log readers of `hoverlab identify` (hoverlab_add_fuzzer,
# tests/CMakeLists.txt): the thrust-stand reader, every accepted log then through
# the sweep and step fits, and the gyro reader with the pendulum fit. Seeded
# with short RCbenchmark, SI, step and gyro logs (tests/identify/fuzz/corpus).
hoverlab_add_fuzzer(identify_logs_fuzz
  SOURCES
    ${CMAKE_SOURCE_DIR}/tests/identify/fuzz/logs_fuzz.cpp
    ${CMAKE_SOURCE_DIR}/identify/csv_text.cpp
    ${CMAKE_SOURCE_DIR}/identify/stand_log.cpp
    ${CMAKE_SOURCE_DIR}/identify/statistics.cpp
    ${CMAKE_SOURCE_DIR}/identify/sweep_fit.cpp
    ${CMAKE_SOURCE_DIR}/identify/step_fit.cpp
    ${CMAKE_SOURCE_DIR}/identify/gyro_log.cpp
    ${CMAKE_SOURCE_DIR}/identify/pendulum_fit.cpp
    ${CMAKE_SOURCE_DIR}/common/file_io.cpp
    ${CMAKE_SOURCE_DIR}/common/output_paths.cpp
  LIBS -lcrypto
  SEEDS ${CMAKE_SOURCE_DIR}/tests/identify/fuzz/corpus
  MAX_LEN 4096
  RUNS 30000)  # every accepted log runs Levenberg-Marquardt fits: 100 000 took 304 s here
