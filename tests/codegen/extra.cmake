# Fuzz target for the gains.json reader and what codegen builds from it
# (hoverlab_add_fuzzer, tests/CMakeLists.txt): seeded with the hand-written
# fixture and the gains `hoverlab design airframes/<name>.toml` writes for each
# shipped airframe (fuzz/corpus/), reduced to the keys the reader reads (the
# analysis blocks dropped) and written without whitespace, so that mutated files
# stay within -max_len; crazyflie2's also has a controller of a type codegen skips.
hoverlab_add_fuzzer(codegen_gains_fuzz
  SOURCES
    ${CMAKE_SOURCE_DIR}/tests/codegen/fuzz/gains_fuzz.cpp
    ${CMAKE_SOURCE_DIR}/codegen/gains_file.cpp
    ${CMAKE_SOURCE_DIR}/codegen/header_writer.cpp
    ${CMAKE_SOURCE_DIR}/codegen/runtime_config.cpp
    ${CMAKE_SOURCE_DIR}/codegen/c_text.cpp
    ${CMAKE_SOURCE_DIR}/codegen/px4_export.cpp
    ${CMAKE_SOURCE_DIR}/codegen/ardupilot_export.cpp
    ${CMAKE_SOURCE_DIR}/codegen/betaflight_export.cpp
    ${CMAKE_SOURCE_DIR}/codegen/stack_export.cpp
    ${CMAKE_SOURCE_DIR}/common/file_io.cpp
    ${CMAKE_SOURCE_DIR}/common/output_paths.cpp
    ${HOVERLAB_FIRMWARE_CORE_SOURCES}
    ${CMAKE_SOURCE_DIR}/firmware/fixed_input.cpp
  LIBS -lcrypto
  SEEDS ${CMAKE_SOURCE_DIR}/tests/codegen/data/gains-fixture.json ${CMAKE_SOURCE_DIR}/tests/codegen/fuzz/corpus
  MAX_LEN 16384)
