# Fuzz target for the airframe loader (hoverlab_add_fuzzer, tests/CMakeLists.txt),
# seeded with the shipped airframes; -max_len keeps mutated files near airframe size.
# Open finding: with toml++'s debug assertions on it reaches an assertion in
# toml++ 3.3 parser::parse_value (input in fuzz/open-findings/); the release
# build, as shipped, rejects that input cleanly with exit 2.
hoverlab_add_fuzzer(model_airframe_fuzz
  SOURCES
    ${CMAKE_SOURCE_DIR}/tests/model/fuzz/airframe_fuzz.cpp
    ${CMAKE_SOURCE_DIR}/model/airframe_loader.cpp
    ${CMAKE_SOURCE_DIR}/common/toml_text.cpp
    ${CMAKE_SOURCE_DIR}/model/mass_properties.cpp
    ${CMAKE_SOURCE_DIR}/model/mixer.cpp
    ${CMAKE_SOURCE_DIR}/model/rotor_authority.cpp
    ${CMAKE_SOURCE_DIR}/model/throttle_map.cpp
    ${CMAKE_SOURCE_DIR}/model/units.cpp
    ${CMAKE_SOURCE_DIR}/common/file_io.cpp
    ${CMAKE_SOURCE_DIR}/common/output_paths.cpp
  LIBS -lcrypto
  SEEDS ${CMAKE_SOURCE_DIR}/airframes ${CMAKE_SOURCE_DIR}/tests/model/fuzz/corpus
  MAX_LEN 8192)
