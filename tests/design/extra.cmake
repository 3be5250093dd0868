# Fuzz target for the readers of `design --spec` and `tune --spec` (hoverlab_add_fuzzer,
# tests/CMakeLists.txt), seeded with the shipped specs.
hoverlab_add_fuzzer(design_spec_fuzz
  SOURCES
    ${CMAKE_SOURCE_DIR}/tests/design/fuzz/spec_fuzz.cpp
    ${CMAKE_SOURCE_DIR}/design/design_spec.cpp
    ${CMAKE_SOURCE_DIR}/design/tune_spec.cpp
    ${CMAKE_SOURCE_DIR}/common/toml_text.cpp
    ${CMAKE_SOURCE_DIR}/common/file_io.cpp
    ${CMAKE_SOURCE_DIR}/common/output_paths.cpp
  LIBS -lcrypto
  SEEDS ${CMAKE_SOURCE_DIR}/design/specs
  MAX_LEN 4096)
