set(hoverlab_design_sources
  analysis.cpp
  balance.cpp
  bryson.cpp
  design_spec.cpp
  gains_file.cpp
  hover_design.cpp
  lyapunov.cpp
  pid_synthesis.cpp
  place.cpp
  riccati.cpp
  staircase.cpp
  state_space.cpp
  tune_ipopt.cpp
  tune_json.cpp
  tune_lqr.cpp
  tune_model.cpp
  tune_problem.cpp
  tune_spec.cpp
)
# The Riccati solvers' small dense kernels and dgeev's steps without the calls
# (dense_kernels.h, hessenberg_eigenvalues.h): a library of their own that
# needs only Eigen's headers, so that their tests run in the sanitizer subset
# (tests/CMakeLists.txt) without building the rest of design/. No product may
# be fused into a sum (-mfma or -march=native in CMAKE_CXX_FLAGS would let the
# compiler): the kernels promise the same bits on every machine, the
# Hessenberg steps LAPACK's.
set(hoverlab_design_kernel_sources dense_kernels.cpp hessenberg_eigenvalues.cpp)
hoverlab_check_listed(${hoverlab_design_sources} ${hoverlab_design_kernel_sources})
add_library(hoverlab_design_kernels ${hoverlab_design_kernel_sources})
target_include_directories(hoverlab_design_kernels PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(hoverlab_design_kernels PUBLIC Eigen3::Eigen PRIVATE hoverlab_warnings)
target_compile_options(hoverlab_design_kernels PRIVATE -ffp-contract=off)
add_library(hoverlab_design ${hoverlab_design_sources} ${CMAKE_SOURCE_DIR}/cmake/empty.cpp)
target_link_libraries(hoverlab_design PUBLIC hoverlab_linearize hoverlab_design_kernels ${LAPACK_LIBRARIES}
  PkgConfig::IPOPT PRIVATE hoverlab_warnings)
# SuiteSparse (KLU, UMFPACK, CHOLMOD through Eigen's support modules): the
# sparse paths of the tuner (design/lyapunov.cpp, design/tune_*.cpp).
find_path(SUITESPARSE_INCLUDE_DIR klu.h PATH_SUFFIXES suitesparse)
find_library(KLU_LIBRARY klu)
find_library(BTF_LIBRARY btf)
find_library(AMD_LIBRARY amd)
find_library(COLAMD_LIBRARY colamd)
find_library(SUITESPARSECONFIG_LIBRARY suitesparseconfig)
foreach(part SUITESPARSE_INCLUDE_DIR KLU_LIBRARY BTF_LIBRARY AMD_LIBRARY COLAMD_LIBRARY SUITESPARSECONFIG_LIBRARY)
  if(NOT ${part})
    message(FATAL_ERROR "SuiteSparse not found (${part}): the tuner's sparse Lyapunov solves need KLU. "
                        "On Debian: apt-get install libsuitesparse-dev (scripts/install-deps does it)")
  endif()
endforeach()
target_include_directories(hoverlab_design PUBLIC ${SUITESPARSE_INCLUDE_DIR})
target_link_libraries(hoverlab_design PUBLIC ${KLU_LIBRARY} ${BTF_LIBRARY} ${AMD_LIBRARY}
  ${COLAMD_LIBRARY} ${SUITESPARSECONFIG_LIBRARY})
