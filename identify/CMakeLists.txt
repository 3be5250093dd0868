# Identification from bench data (`hoverlab identify`): the thrust-stand log
# reader, the statistics every fit reports its interval with, the sweep fit
# (k_T, k_Q, throttle map), the step fit (motor time constants) and the
# pendulum fit (the period of a swing from a gyro log). Knows
# nothing of airframe files: the command writes the fitted numbers as an
# airframe fragment. Every .cpp here is listed (cmake/sources.cmake).
set(hoverlab_identify_sources
  csv_text.cpp
  stand_log.cpp
  statistics.cpp
  sweep_fit.cpp
  step_fit.cpp
  gyro_log.cpp
  pendulum_fit.cpp
)
hoverlab_check_listed(${hoverlab_identify_sources})
add_library(hoverlab_identify ${hoverlab_identify_sources})
target_include_directories(hoverlab_identify PUBLIC ${CMAKE_SOURCE_DIR} ${CMAKE_BINARY_DIR}/generated)
target_link_libraries(hoverlab_identify PUBLIC hoverlab_common Eigen3::Eigen PRIVATE hoverlab_warnings)
