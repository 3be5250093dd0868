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

# Fuzz target for the reader of Monte Carlo partials (`hoverlab merge`). Seeds: partials written
# by `hoverlab validate airframes/crazyflie2.toml --gains G --seed 3 --shard ...` (G from
# `hoverlab design`): hover-noise 2 runs, shard 1/1; recovery-45deg 6 runs, shard 1/2;
# hover-noise 3 runs with --stack px4, shard 2/3. Written compact, with airframe.text and
# gains.text (opaque to the reader, 100 KB for the gains) replaced by one line and their sha256
# recomputed. A partial is tens of kilobytes of JSON, so fewer runs than the other readers.
hoverlab_add_fuzzer(validate_partial_fuzz
  SOURCES
    ${CMAKE_SOURCE_DIR}/tests/validate/fuzz/partial_fuzz.cpp
    ${CMAKE_SOURCE_DIR}/validate/monte_carlo_partial.cpp
    ${CMAKE_SOURCE_DIR}/validate/monte_carlo_result.cpp
    ${CMAKE_SOURCE_DIR}/validate/metric_summary.cpp
    ${CMAKE_SOURCE_DIR}/validate/scenario.cpp
    ${CMAKE_SOURCE_DIR}/common/toml_text.cpp
    ${CMAKE_BINARY_DIR}/generated/validate_builtin_scenarios.cpp
    ${CMAKE_SOURCE_DIR}/common/file_io.cpp
    ${CMAKE_SOURCE_DIR}/common/output_paths.cpp
  LIBS -lcrypto
  SEEDS ${CMAKE_SOURCE_DIR}/tests/validate/fuzz/partial_corpus
  MAX_LEN 65536
  RUNS 10000)
