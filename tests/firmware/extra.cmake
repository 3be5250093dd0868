# QEMU comparisons of the Cortex-M self-test images with their host builds
# (firmware/targets/targets.cmake builds both).
add_executable(hoverlab_selftest_compare ${CMAKE_CURRENT_LIST_DIR}/selftest_compare.cpp)
# The compiler tricks change no value: the host self-test without them prints the same bits.
foreach(numeric float q15 q31)
  if(TARGET hoverlab_selftest_host_${numeric}_portable)
    add_test(NAME firmware_without_compiler_tricks_${numeric}_matches
      COMMAND ${CMAKE_COMMAND} -D TRICKS=$<TARGET_FILE:hoverlab_selftest_host_${numeric}>
              -D PORTABLE=$<TARGET_FILE:hoverlab_selftest_host_${numeric}_portable>
              -D COMPARE=$<TARGET_FILE:hoverlab_selftest_compare>
              -D OUT=${CMAKE_BINARY_DIR}/firmware-selftest/portable_${numeric}
              -P ${CMAKE_CURRENT_LIST_DIR}/run_portable_compare.cmake)
  endif()
endforeach()
if(HOVERLAB_FIRMWARE_IMAGES_BUILT AND HOVERLAB_QEMU_ARM)
  foreach(case "m4f_float;m4f;float;float" "m0_q15;m0;q15;exact" "m0_q31;m0;q31;exact")
    list(GET case 0 image)
    list(GET case 1 cpu)
    list(GET case 2 numeric)
    list(GET case 3 mode)
    add_test(NAME firmware_qemu_${image}_matches_host
      COMMAND ${CMAKE_COMMAND} -D QEMU=${HOVERLAB_QEMU_ARM} -D MACHINE=${HOVERLAB_MACHINE_${cpu}}
              -D IMAGE=${HOVERLAB_IMAGE_hoverlab_selftest_${image}}
              -D HOST=$<TARGET_FILE:hoverlab_selftest_host_${numeric}>
              -D COMPARE=$<TARGET_FILE:hoverlab_selftest_compare> -D MODE=${mode}
              -D OUT=${CMAKE_BINARY_DIR}/firmware-selftest/${image}
              -P ${CMAKE_CURRENT_LIST_DIR}/run_qemu_compare.cmake)
    set_tests_properties(firmware_qemu_${image}_matches_host PROPERTIES TIMEOUT 300)
  endforeach()
endif()
