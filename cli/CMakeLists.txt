add_executable(hoverlab
  main.cpp
  cmd_airframe.cpp
  cmd_linearize.cpp
  cmd_matrix.cpp
  matrix_problem.cpp
  cmd_design.cpp
  cmd_codegen.cpp
  cmd_validate.cpp
  progress.cpp
)
target_link_libraries(hoverlab PRIVATE hoverlab_model hoverlab_linearize hoverlab_design
  hoverlab_codegen hoverlab_validate CLI11::CLI11 nlohmann_json::nlohmann_json hoverlab_warnings)
