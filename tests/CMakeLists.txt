find_package(GTest REQUIRED)
include(GoogleTest)

# The test executables scripts/test-sanitize runs by default (CTest label
# `sanitize`, built by the target hoverlab_sanitize_subset): the airframe
# loader and the model library, the output-path ownership code, the firmware
# host library, the matrix commands' JSON writer and the Riccati solvers' dense
# kernels and Hessenberg steps (their own small library). They need neither the
# rest of design/ nor the hoverlab binary, whose Eigen-heavy objects take about
# 40 s each under ASan on this machine:
# that keeps the job within CI's time. The readers that design/, codegen and
# validate/ feed (gains.json, scenarios, the matrix problems) are exercised
# under ASan + UBSan by the fuzz targets (label `fuzz`), codegen and the
# firmware flying what the gains reader accepts included;
# `scripts/test-sanitize --all` runs the whole suite (docs/testing.md).
set(HOVERLAB_SANITIZE_SUBSET
  test_model_airframe_loader test_model_units test_model_throttle_map test_model_mixer
  test_model_mass_properties test_common_file_io test_common_output_paths
  test_firmware_controller test_cli_json_writer test_design_dense_kernels test_design_hessenberg_eigenvalues)
add_custom_target(hoverlab_sanitize_subset DEPENDS ${HOVERLAB_SANITIZE_SUBSET})

# hoverlab_add_test(NAME SOURCES... LIBS ...): one gtest executable whose
# tests are registered with CTest one by one. Tests run from the repository
# root, so they read airframes/ by relative path; HOVERLAB_CLI is the built
# command for end-to-end tests (tests/cli/ only, which therefore depend on it;
# test_cli_exit_status and test_cli_tune_command call libraries of cli/ and do not).
function(hoverlab_add_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest GTest::gtest_main hoverlab_warnings)
  target_compile_definitions(${name} PRIVATE
    HOVERLAB_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
    HOVERLAB_CLI="$<TARGET_FILE:hoverlab>"
    HOVERLAB_MPIRUN="$<$<BOOL:${HOVERLAB_MPI_FOUND}>:${HOVERLAB_MPIEXEC}>")
  if(name MATCHES "^test_cli_" AND NOT name MATCHES "^test_cli_(exit_status|tune_command|matrix_problem|json_writer)$")
    add_dependencies(${name} hoverlab)
  endif()
  set(labels "")
  if(name IN_LIST HOVERLAB_SANITIZE_SUBSET)
    set(labels sanitize)
  endif()
  gtest_discover_tests(${name} WORKING_DIRECTORY ${CMAKE_SOURCE_DIR} DISCOVERY_TIMEOUT 60
    PROPERTIES LABELS "${labels}")
endfunction()

# hoverlab_add_fuzzer(NAME SOURCES... SEEDS... [LIBS...] [MAX_LEN n] [RUNS n]
#                     [MAX_TOTAL_TIME s] [SEED n]): a libFuzzer target and the
# CTest test (label `fuzz`) that runs it bounded. The project compiles with
# g++; libFuzzer needs clang, so each fuzzer is built by custom commands that
# invoke clang++ directly on the sources it needs, with toml++ in header-only
# mode so the parser itself is instrumented (ASan, UBSan, no recovery). NDEBUG
# as in the shipped build. SEEDS are files or directories (their files are the
# seeds); the test runs on a scratch copy, so nothing is written into the
# source tree. RUNS (default 100000) executions with a fixed seed are the
# test; MAX_TOTAL_TIME (default 900 s) is only a safety limit, and the test
# fails if it stopped the run before RUNS (tests/run_fuzz.cmake).
if(HOVERLAB_BUILD_FUZZERS)
  find_program(HOVERLAB_CLANGXX NAMES clang++ clang++-14)
  if(NOT HOVERLAB_CLANGXX)
    message(STATUS "clang++ not found: fuzz targets disabled")
  endif()
endif()
function(hoverlab_add_fuzzer name)
  if(NOT HOVERLAB_BUILD_FUZZERS OR NOT HOVERLAB_CLANGXX)
    return()
  endif()
  cmake_parse_arguments(ARG "" "MAX_LEN;RUNS;MAX_TOTAL_TIME;SEED" "SOURCES;SEEDS;LIBS" ${ARGN})
  if(NOT ARG_MAX_LEN)
    set(ARG_MAX_LEN 8192)
  endif()
  if(NOT ARG_RUNS)
    set(ARG_RUNS 100000)
  endif()
  if(NOT ARG_MAX_TOTAL_TIME)
    set(ARG_MAX_TOTAL_TIME 900)
  endif()
  if(NOT ARG_SEED)
    set(ARG_SEED 2)
  endif()
  set(binary ${CMAKE_BINARY_DIR}/tests/fuzz/${name})
  set(objects_dir ${CMAKE_BINARY_DIR}/tests/fuzz/${name}.objects)
  set(sanitizers -fsanitize=address,undefined -fno-sanitize-recover=undefined)
  # One object per source, so that ninja builds them in parallel and a change rebuilds
  # one file; -MD gives ninja the header dependencies.
  set(objects "")
  foreach(source ${ARG_SOURCES})
    get_filename_component(stem ${source} NAME_WE)
    string(SHA1 tag ${source})
    string(SUBSTRING ${tag} 0 8 tag)
    set(object ${objects_dir}/${stem}-${tag}.o)
    add_custom_command(
      OUTPUT ${object}
      COMMAND ${CMAKE_COMMAND} -E make_directory ${objects_dir}
      COMMAND ${CMAKE_CXX_COMPILER_LAUNCHER} ${HOVERLAB_CLANGXX} -std=c++20 -O1 -g -fsanitize=fuzzer-no-link ${sanitizers}
              -Wno-unknown-warning-option -DNDEBUG -DTOML_HEADER_ONLY=1 -DTOML_EXCEPTIONS=1
              -I${CMAKE_SOURCE_DIR} -I${CMAKE_BINARY_DIR}/generated -I${EIGEN3_INCLUDE_DIR}
              -MD -MF ${object}.d -c ${source} -o ${object}
      DEPENDS ${source} ${CMAKE_BINARY_DIR}/generated/hoverlab_version.h
      DEPFILE ${object}.d
      COMMENT "clang++ ${name}: ${stem}"
      VERBATIM)
    list(APPEND objects ${object})
  endforeach()
  add_custom_command(
    OUTPUT ${binary}
    COMMAND ${HOVERLAB_CLANGXX} -fsanitize=fuzzer ${sanitizers} ${objects} ${ARG_LIBS} -o ${binary}
    DEPENDS ${objects}
    COMMENT "Linking ${name} (libFuzzer, ASan, UBSan)"
    VERBATIM)
  add_custom_target(${name} ALL DEPENDS ${binary})
  add_test(NAME ${name}
    COMMAND ${CMAKE_COMMAND}
            -DFUZZER=${binary} "-DSEEDS=${ARG_SEEDS}" -DCORPUS=${CMAKE_BINARY_DIR}/tests/fuzz/${name}_corpus
            -DRUNS=${ARG_RUNS} -DMAX_LEN=${ARG_MAX_LEN} -DMAX_TOTAL_TIME=${ARG_MAX_TOTAL_TIME} -DSEED=${ARG_SEED}
            -P ${CMAKE_CURRENT_FUNCTION_LIST_DIR}/run_fuzz.cmake)
  math(EXPR timeout "${ARG_MAX_TOTAL_TIME} + 60")
  set_tests_properties(${name} PROPERTIES LABELS fuzz TIMEOUT ${timeout})
endfunction()

# tests/<folder>/<name>_test.cpp becomes the executable test_<folder>_<name>,
# linked with hoverlab_<folder> (and everything below it). A folder may add
# its own CMakeLists.txt fragment named extra.cmake for special targets.
foreach(folder common model identify linearize design codegen firmware validate cli)
  file(GLOB tests_in_folder CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${folder}/*_test.cpp)
  foreach(source ${tests_in_folder})
    get_filename_component(stem ${source} NAME_WE)
    string(REGEX REPLACE "_test$" "" stem ${stem})
    set(library hoverlab_${folder})
    if(folder STREQUAL "cli")
      set(library hoverlab_validate hoverlab_codegen hoverlab_cli_tune nlohmann_json::nlohmann_json)
    endif()
    if(stem STREQUAL "exit_status" AND folder STREQUAL "cli")
      # Calls main()'s error mapping directly: needs neither the command nor the stages.
      set(library hoverlab_cli_exit_status)
    endif()
    if(stem MATCHES "^(matrix_problem|json_writer)$" AND folder STREQUAL "cli")
      set(library hoverlab_cli_matrix)  # the readers and the writer alone, without the command
    endif()
    if(stem STREQUAL "dense_kernels" AND folder STREQUAL "design")
      set(library hoverlab_design_kernels)  # the kernels alone, without the rest of design/
    endif()
    if(stem STREQUAL "hessenberg_eigenvalues" AND folder STREQUAL "design")
      set(library hoverlab_design_kernels ${LAPACK_LIBRARIES})  # compared with LAPACK's own
    endif()
    if(folder STREQUAL "firmware")
      set(library hoverlab_firmware_host)
    endif()
    hoverlab_add_test(test_${folder}_${stem} SOURCES ${source} LIBS ${library})
  endforeach()
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${folder}/extra.cmake)
    include(${CMAKE_CURRENT_SOURCE_DIR}/${folder}/extra.cmake)
  endif()
endforeach()

# Rules the product sources keep (no assert(): it vanishes in the Release build).
hoverlab_add_test(test_source_rules SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/source_rules_test.cpp)
