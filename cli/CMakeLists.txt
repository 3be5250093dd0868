# How main() reports errors and picks the exit status; a library of its own so
# that tests/cli/exit_status_test.cpp can call it without the whole command.
add_library(hoverlab_cli_exit_status exit_status.cpp)
target_link_libraries(hoverlab_cli_exit_status PUBLIC hoverlab_model PRIVATE hoverlab_warnings)

# The `hoverlab tune` pipeline (load, design, tune, write), a library so that
# tests/cli/tune_command_test.cpp calls it without the command line.
add_library(hoverlab_cli_tune tune_command.cpp)
target_link_libraries(hoverlab_cli_tune PUBLIC hoverlab_design PRIVATE hoverlab_warnings)

# The matrix commands' JSON reader (full and plain-layout) and result writer, a
# library so that tests/cli/matrix_problem_test.cpp compares the two readers
# and tests/cli/json_writer_test.cpp the writer against nlohmann directly.
add_library(hoverlab_cli_matrix matrix_problem.cpp json_writer.cpp)
target_link_libraries(hoverlab_cli_matrix PUBLIC hoverlab_common Eigen3::Eigen nlohmann_json::nlohmann_json
  PRIVATE hoverlab_warnings)

# The MPI world of a validate run (cli/mpi_world.h): real MPI when found,
# a world of one otherwise.
add_library(hoverlab_cli_mpi mpi_world.cpp)
target_include_directories(hoverlab_cli_mpi PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(hoverlab_cli_mpi PRIVATE hoverlab_warnings)
if(HOVERLAB_MPI_FOUND)
  target_link_libraries(hoverlab_cli_mpi PRIVATE MPI::MPI_C)
  # The C API only: Open MPI's and MPICH's deprecated C++ bindings are not linked.
  target_compile_definitions(hoverlab_cli_mpi PRIVATE HOVERLAB_HAVE_MPI OMPI_SKIP_MPICXX MPICH_SKIP_MPICXX)
endif()

set(hoverlab_command_sources
  main.cpp
  cmd_airframe.cpp
  cmd_linearize.cpp
  cmd_matrix.cpp
  cmd_design.cpp
  cmd_codegen.cpp
  cmd_export.cpp
  cmd_validate.cpp
  cmd_identify.cpp
  cmd_identify_pendulum.cpp
  uncertainty_fragment.cpp
  progress.cpp
)
hoverlab_check_listed(${hoverlab_command_sources} exit_status.cpp tune_command.cpp matrix_problem.cpp json_writer.cpp mpi_world.cpp)
add_executable(hoverlab ${hoverlab_command_sources})
target_link_libraries(hoverlab PRIVATE hoverlab_cli_exit_status hoverlab_cli_tune hoverlab_cli_matrix hoverlab_cli_mpi hoverlab_model hoverlab_identify hoverlab_linearize
  hoverlab_design hoverlab_codegen hoverlab_validate CLI11::CLI11 nlohmann_json::nlohmann_json hoverlab_warnings)
