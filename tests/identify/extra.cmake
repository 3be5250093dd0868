# Fuzz target for the thrust-stand CSV reader (hoverlab_add_fuzzer,
# tests/CMakeLists.txt): every accepted log also goes through the sweep and
# step fits. Seeded with short RCbenchmark and SI logs (tests/identify/fuzz/corpus).
hoverlab_add_fuzzer(identify_stand_log_fuzz
  SOURCES
    ${CMAKE_SOURCE_DIR}/tests/identify/fuzz/stand_log_fuzz.cpp
    ${CMAKE_SOURCE_DIR}/identify/stand_log.cpp
    ${CMAKE_SOURCE_DIR}/identify/statistics.cpp
    ${CMAKE_SOURCE_DIR}/identify/sweep_fit.cpp
    ${CMAKE_SOURCE_DIR}/identify/step_fit.cpp
    ${CMAKE_SOURCE_DIR}/common/file_io.cpp
    ${CMAKE_SOURCE_DIR}/common/output_paths.cpp
  LIBS -lcrypto
  SEEDS ${CMAKE_SOURCE_DIR}/tests/identify/fuzz/corpus
  MAX_LEN 4096)
