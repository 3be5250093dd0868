# One concept per file pair; every .cpp here is listed (cmake/sources.cmake).
set(hoverlab_model_sources
  airframe_loader.cpp
  dynamics.cpp
  mass_properties.cpp
  mixer.cpp
  rotor_authority.cpp
  throttle_map.cpp
  units.cpp
)
hoverlab_check_listed(${hoverlab_model_sources})
add_library(hoverlab_model ${hoverlab_model_sources})
target_include_directories(hoverlab_model PUBLIC ${CMAKE_SOURCE_DIR} ${CMAKE_BINARY_DIR}/generated)
target_link_libraries(hoverlab_model PUBLIC hoverlab_common Eigen3::Eigen PkgConfig::TOMLPP nlohmann_json::nlohmann_json
  PRIVATE hoverlab_warnings)
