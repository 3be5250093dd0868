# Runs one libFuzzer target bounded over a fresh copy of its seeds (CTest,
# hoverlab_add_fuzzer in tests/CMakeLists.txt). Deterministic (fixed seed,
# fixed run count) so CI is repeatable. Fails on any finding (a crash, a
# sanitizer report, a leak, a timeout, an exception the reader must not
# throw) and when fewer than RUNS inputs were executed: MAX_TOTAL_TIME is a
# safety limit for a slow machine, not a way to pass. The crashing input is
# written beside the corpus as <name>-crash-<sha1>; reproduce with
# `build/tests/fuzz/<name> <that file>`. Longer runs: run the binary by hand
# with -max_total_time=N on a copy of the seeds.
# Invoked with FUZZER, SEEDS (files or directories), CORPUS, RUNS, MAX_LEN,
# MAX_TOTAL_TIME and SEED.
file(REMOVE_RECURSE ${CORPUS})
file(MAKE_DIRECTORY ${CORPUS})
foreach(seed ${SEEDS})
  if(NOT EXISTS ${seed})
    message(FATAL_ERROR "seed path ${seed} does not exist")
  elseif(IS_DIRECTORY ${seed})
    file(GLOB files LIST_DIRECTORIES false ${seed}/*)
  else()
    set(files ${seed})
  endif()
  if(NOT files)
    message(FATAL_ERROR "no seed files in ${seed}")
  endif()
  # Seeds from different directories may share a name: prefix a hash of the path.
  foreach(f ${files})
    get_filename_component(stem ${f} NAME)
    string(SHA1 tag ${f})
    string(SUBSTRING ${tag} 0 8 tag)
    configure_file(${f} ${CORPUS}/${tag}-${stem} COPYONLY)
  endforeach()
endforeach()
get_filename_component(name ${FUZZER} NAME)
set(ENV{ASAN_OPTIONS} "detect_leaks=1:abort_on_error=0")
set(ENV{UBSAN_OPTIONS} "print_stacktrace=1")
string(TIMESTAMP start "%s")
execute_process(
  COMMAND ${FUZZER} -seed=${SEED} -runs=${RUNS} -max_len=${MAX_LEN} -max_total_time=${MAX_TOTAL_TIME}
          -timeout=10 -rss_limit_mb=2048 -print_final_stats=1
          -artifact_prefix=${CORPUS}/../${name}-
          ${CORPUS}
  RESULT_VARIABLE status
  ERROR_VARIABLE log
  OUTPUT_VARIABLE out)
string(TIMESTAMP stop "%s")
math(EXPR seconds "${stop} - ${start}")
if(NOT status EQUAL 0)
  message("${log}")
  message(FATAL_ERROR "${name} failed (exit ${status}); the input is ${name}-crash-* (or -leak-, -timeout-) "
                      "beside ${CORPUS}")
endif()
string(REGEX MATCH "stat::number_of_executed_units: *([0-9]+)" match "${log}")
set(executed ${CMAKE_MATCH_1})
if(NOT executed)
  message("${log}")
  message(FATAL_ERROR "${name}: no stat::number_of_executed_units in the fuzzer's output")
endif()
message("${name}: ${executed} executions in ${seconds} s, no finding")
if(executed LESS RUNS)
  message(FATAL_ERROR "${name}: stopped by -max_total_time=${MAX_TOTAL_TIME} after ${executed} of ${RUNS} "
                      "executions: the machine is too slow for this bound")
endif()
