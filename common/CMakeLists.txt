# Infrastructure every stage shares and that knows nothing about vehicles:
# the error types and the exit codes they map to (errors.h), whole-or-nothing
# file writes and input provenance (file_io), output paths that replace only
# what hoverlab made (output_paths), and the guard in front of the TOML
# parser (toml_text). Every .cpp here is listed (cmake/sources.cmake).
set(hoverlab_common_sources
  file_io.cpp
  output_paths.cpp
  toml_text.cpp
)
hoverlab_check_listed(${hoverlab_common_sources})
add_library(hoverlab_common ${hoverlab_common_sources})
target_include_directories(hoverlab_common PUBLIC ${CMAKE_SOURCE_DIR} ${CMAKE_BINARY_DIR}/generated)
target_link_libraries(hoverlab_common PUBLIC nlohmann_json::nlohmann_json PRIVATE OpenSSL::Crypto hoverlab_warnings)
