# Fuzz target for the matrix JSON reader of care|dare|lqr|dlqr|place
# (hoverlab_add_fuzzer, tests/CMakeLists.txt); tiny problems also run the
# solvers. Seeded with small problems of tests/cli/matrix_cli_test.cpp.
hoverlab_add_fuzzer(cli_matrix_fuzz
  SOURCES
    ${CMAKE_SOURCE_DIR}/tests/cli/fuzz/matrix_fuzz.cpp
    ${CMAKE_SOURCE_DIR}/cli/matrix_problem.cpp
    ${CMAKE_SOURCE_DIR}/design/riccati.cpp
    ${CMAKE_SOURCE_DIR}/design/dense_kernels.cpp
    ${CMAKE_SOURCE_DIR}/design/hessenberg_eigenvalues.cpp
    ${CMAKE_SOURCE_DIR}/design/place.cpp
    ${CMAKE_SOURCE_DIR}/design/staircase.cpp
    ${CMAKE_SOURCE_DIR}/design/balance.cpp
  LIBS ${LAPACK_LIBRARIES}
  SEEDS ${CMAKE_SOURCE_DIR}/tests/cli/fuzz/corpus
  MAX_LEN 2048)
