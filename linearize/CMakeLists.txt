set(hoverlab_linearize_sources
  linear_model.cpp
  trim.cpp
)
hoverlab_check_listed(${hoverlab_linearize_sources})
add_library(hoverlab_linearize ${hoverlab_linearize_sources} ${CMAKE_SOURCE_DIR}/cmake/empty.cpp)
target_link_libraries(hoverlab_linearize PUBLIC hoverlab_model PRIVATE hoverlab_warnings)
