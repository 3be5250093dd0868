# gains.json -> C headers (docs/firmware.md). Links the host firmware library:
# the runtime configs are checked with the very hl_init the firmware runs.
set(hoverlab_codegen_sources
  airframe_match.cpp
  ardupilot_export.cpp
  betaflight_export.cpp
  c_text.cpp
  gains_file.cpp
  header_writer.cpp
  px4_export.cpp
  runtime_config.cpp
  stack_export.cpp
)
hoverlab_check_listed(${hoverlab_codegen_sources})
add_library(hoverlab_codegen ${hoverlab_codegen_sources} ${CMAKE_SOURCE_DIR}/cmake/empty.cpp)
target_link_libraries(hoverlab_codegen PUBLIC hoverlab_design hoverlab_firmware_host PRIVATE hoverlab_warnings)
