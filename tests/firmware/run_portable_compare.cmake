# ctest driver: the host self-test built with the compiler tricks and without them
# (-DHL_NO_COMPILER_TRICKS) must print the same bits (selftest_compare exact).
# -D TRICKS= PORTABLE= COMPARE= OUT=
file(MAKE_DIRECTORY ${OUT})
foreach(build TRICKS PORTABLE)
  execute_process(COMMAND ${${build}} OUTPUT_FILE ${OUT}/${build}.txt RESULT_VARIABLE rc TIMEOUT 120)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "${${build}} failed (${rc})")
  endif()
endforeach()
execute_process(COMMAND ${COMPARE} exact ${OUT}/TRICKS.txt ${OUT}/PORTABLE.txt RESULT_VARIABLE cmp_rc)
if(NOT cmp_rc EQUAL 0)
  message(FATAL_ERROR "with and without compiler tricks the self-test differs (see ${OUT})")
endif()
