# How main() reports errors and picks the exit status; a library of its own so
# that tests/cli/exit_status_test.cpp can call it without the whole command.
add_library(hoverlab_cli_exit_status exit_status.cpp)
target_link_libraries(hoverlab_cli_exit_status PUBLIC hoverlab_model PRIVATE hoverlab_warnings)

# The `hoverlab tune` pipeline (load, design, tune, write), a library so that
# tests/cli/tune_command_test.cpp calls it without the command line.
add_library(hoverlab_cli_tune tune_command.cpp)
target_link_libraries(hoverlab_cli_tune PUBLIC hoverlab_design PRIVATE hoverlab_warnings)

set(hoverlab_command_sources
  main.cpp
  cmd_airframe.cpp
  cmd_linearize.cpp
  cmd_matrix.cpp
  matrix_problem.cpp
  cmd_design.cpp
  cmd_codegen.cpp
  cmd_validate.cpp
  cmd_identify.cpp
  cmd_identify_pendulum.cpp
  progress.cpp
)
hoverlab_check_listed(${hoverlab_command_sources} exit_status.cpp tune_command.cpp)
add_executable(hoverlab ${hoverlab_command_sources})
target_link_libraries(hoverlab PRIVATE hoverlab_cli_exit_status hoverlab_cli_tune hoverlab_model hoverlab_identify hoverlab_linearize
  hoverlab_design hoverlab_codegen hoverlab_validate CLI11::CLI11 nlohmann_json::nlohmann_json hoverlab_warnings)
