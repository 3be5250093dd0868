# Fuzz target for the scenario reader (hoverlab_add_fuzzer, tests/CMakeLists.txt),
# seeded with the shipped scenarios.
hoverlab_add_fuzzer(validate_scenario_fuzz
  SOURCES
    ${CMAKE_SOURCE_DIR}/tests/validate/fuzz/scenario_fuzz.cpp
    ${CMAKE_SOURCE_DIR}/validate/scenario.cpp
    ${CMAKE_SOURCE_DIR}/common/toml_text.cpp
    ${CMAKE_BINARY_DIR}/generated/validate_builtin_scenarios.cpp
    ${CMAKE_SOURCE_DIR}/common/file_io.cpp
    ${CMAKE_SOURCE_DIR}/common/output_paths.cpp
  LIBS -lcrypto
  SEEDS ${CMAKE_SOURCE_DIR}/validate/scenarios ${CMAKE_SOURCE_DIR}/tests/validate/fuzz/corpus
  MAX_LEN 4096)
