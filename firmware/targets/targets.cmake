# Generated gains headers and the Cortex-M images (docs/firmware.md).
#
# HOVERLAB_FIRMWARE_GAINS_DIR: a directory holding float/, q15/ and q31/
# subdirectories, each with the hoverlab_gains.h that `hoverlab codegen`
# writes. Empty (the default): the build generates them from
# HOVERLAB_FIRMWARE_GAINS_JSON with the built hoverlab binary.
# By default `hoverlab design airframes/dji-f450.toml` runs first
# (HOVERLAB_FIRMWARE_GAINS_FROM_AIRFRAME); set that empty to generate from
# HOVERLAB_FIRMWARE_GAINS_JSON (the hand-written fixture) instead.
set(HOVERLAB_FIRMWARE_GAINS_DIR "" CACHE PATH "Directory with float/ q15/ q31/ generated headers (empty: generate)")
set(HOVERLAB_FIRMWARE_GAINS_JSON "${CMAKE_SOURCE_DIR}/tests/codegen/data/gains-fixture.json"
    CACHE FILEPATH "gains.json the default headers are generated from")
set(HOVERLAB_FIRMWARE_GAINS_FROM_AIRFRAME "${CMAKE_SOURCE_DIR}/airframes/dji-f450.toml" CACHE FILEPATH
    "Airframe to run 'hoverlab design' on for the default headers (empty: use HOVERLAB_FIRMWARE_GAINS_JSON)")

set(hl_fw_numerics float q15 q31)
if(HOVERLAB_FIRMWARE_GAINS_DIR)
  set(hl_gains_root ${HOVERLAB_FIRMWARE_GAINS_DIR})
  add_custom_target(hoverlab_firmware_gains)
else()
  set(hl_gains_root ${CMAKE_BINARY_DIR}/firmware-gains)
  set(hl_gains_json ${HOVERLAB_FIRMWARE_GAINS_JSON})
  set(hl_gains_deps ${HOVERLAB_FIRMWARE_GAINS_JSON})
  if(HOVERLAB_FIRMWARE_GAINS_FROM_AIRFRAME)
    set(hl_gains_json ${hl_gains_root}/gains.json)
    add_custom_command(OUTPUT ${hl_gains_json}
      COMMAND ${CMAKE_COMMAND} -E make_directory ${hl_gains_root}
      COMMAND $<TARGET_FILE:hoverlab> design ${HOVERLAB_FIRMWARE_GAINS_FROM_AIRFRAME} -o ${hl_gains_json}
      DEPENDS hoverlab ${HOVERLAB_FIRMWARE_GAINS_FROM_AIRFRAME}
      WORKING_DIRECTORY ${CMAKE_SOURCE_DIR}
      COMMENT "hoverlab design ${HOVERLAB_FIRMWARE_GAINS_FROM_AIRFRAME}")
    set(hl_gains_deps ${hl_gains_json})
  endif()
  set(hl_gains_outputs)
  foreach(numeric ${hl_fw_numerics})
    add_custom_command(OUTPUT ${hl_gains_root}/${numeric}/hoverlab_gains.h
      COMMAND $<TARGET_FILE:hoverlab> codegen ${hl_gains_json} --numeric ${numeric} -o ${hl_gains_root}/${numeric}
      DEPENDS hoverlab ${hl_gains_deps}
      COMMENT "hoverlab codegen --numeric ${numeric}")
    list(APPEND hl_gains_outputs ${hl_gains_root}/${numeric}/hoverlab_gains.h)
  endforeach()
  add_custom_target(hoverlab_firmware_gains DEPENDS ${hl_gains_outputs})
endif()
set(HOVERLAB_FIRMWARE_GAINS_ROOT ${hl_gains_root} CACHE INTERNAL "generated gains headers")

# Host builds of the self-test (the reference the QEMU runs are compared with).
foreach(numeric ${hl_fw_numerics})
  add_executable(hoverlab_selftest_host_${numeric}
    ${CMAKE_CURRENT_SOURCE_DIR}/targets/selftest.cpp ${CMAKE_CURRENT_SOURCE_DIR}/targets/host_io.c)
  add_dependencies(hoverlab_selftest_host_${numeric} hoverlab_firmware_gains)
  target_include_directories(hoverlab_selftest_host_${numeric} PRIVATE ${hl_gains_root}/${numeric})
  target_link_libraries(hoverlab_selftest_host_${numeric} PRIVATE hoverlab_firmware_host)
  set_target_properties(hoverlab_selftest_host_${numeric} PROPERTIES CXX_STANDARD 17)
  target_compile_options(hoverlab_selftest_host_${numeric} PRIVATE
    $<$<COMPILE_LANGUAGE:CXX>:${HOVERLAB_FIRMWARE_FLAGS}>)
  # The same self-test with the core built without any compiler trick (firmware/compiler_tricks.h,
  # portable fallback): tests/firmware checks that it prints the same bits.
  add_executable(hoverlab_selftest_host_${numeric}_portable
    ${CMAKE_CURRENT_SOURCE_DIR}/targets/selftest.cpp ${CMAKE_CURRENT_SOURCE_DIR}/targets/host_io.c
    ${HOVERLAB_FIRMWARE_CORE_SOURCES} ${CMAKE_CURRENT_SOURCE_DIR}/fixed_input.cpp)
  add_dependencies(hoverlab_selftest_host_${numeric}_portable hoverlab_firmware_gains)
  target_include_directories(hoverlab_selftest_host_${numeric}_portable PRIVATE ${hl_gains_root}/${numeric}
    ${CMAKE_SOURCE_DIR})
  target_compile_definitions(hoverlab_selftest_host_${numeric}_portable PRIVATE HL_NO_COMPILER_TRICKS)
  set_target_properties(hoverlab_selftest_host_${numeric}_portable PROPERTIES CXX_STANDARD 17)
  target_compile_options(hoverlab_selftest_host_${numeric}_portable PRIVATE
    $<$<COMPILE_LANGUAGE:CXX>:${HOVERLAB_FIRMWARE_FLAGS}>)
endforeach()

# The toolchain `hoverlab validate --pil` builds each vehicle's processor-in-the-loop image with
# (validate/pil_image.cpp): the same compilers, flags, sources and linker scripts as the images
# below, written into a generated header. Without the cross compiler the header says so and
# `--pil` exits 1 naming what is missing; the SIL build is unaffected.
function(hoverlab_write_pil_toolchain available)
  set(HL_PIL_AVAILABLE ${available})
  foreach(list_name HOVERLAB_CPU_m4f HOVERLAB_CPU_m0 HOVERLAB_TUNE_m4f HOVERLAB_TUNE_m0 HOVERLAB_CROSS_COMMON
                    HOVERLAB_CROSS_CFLAGS HOVERLAB_FIRMWARE_FLAGS hl_pil_sources)
    set(items "")
    foreach(item ${${list_name}})
      string(APPEND items "\"${item}\", ")
    endforeach()
    set(HL_PIL_${list_name} "${items}")
  endforeach()
  configure_file(${CMAKE_SOURCE_DIR}/validate/pil_toolchain.h.in ${CMAKE_BINARY_DIR}/generated/pil_toolchain.h @ONLY)
endfunction()
set(hl_pil_sources ${HOVERLAB_FIRMWARE_CORE_SOURCES} ${CMAKE_CURRENT_SOURCE_DIR}/fixed_input.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/targets/pil.cpp ${CMAKE_CURRENT_SOURCE_DIR}/targets/startup.c
    ${CMAKE_CURRENT_SOURCE_DIR}/targets/semihost.c)

# ---- Cortex-M cross builds -------------------------------------------------
find_program(HOVERLAB_ARM_GCC arm-none-eabi-gcc)
find_program(HOVERLAB_ARM_GXX arm-none-eabi-g++)
find_program(HOVERLAB_ARM_SIZE arm-none-eabi-size)
find_program(HOVERLAB_ARM_NM arm-none-eabi-nm)
find_program(HOVERLAB_QEMU_ARM qemu-system-arm)
set(HOVERLAB_FIRMWARE_IMAGES_BUILT OFF CACHE INTERNAL "")
if(NOT HOVERLAB_ARM_GCC OR NOT HOVERLAB_ARM_GXX)
  message(STATUS "arm-none-eabi-gcc not found: Cortex-M images are not built")
  hoverlab_write_pil_toolchain(0)
  return()
endif()
set(HOVERLAB_FIRMWARE_IMAGES_BUILT ON CACHE INTERNAL "")

set(HOVERLAB_CPU_m4f -mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16 CACHE INTERNAL "")
set(HOVERLAB_CPU_m0 -mcpu=cortex-m0 -mthumb -mfloat-abi=soft CACHE INTERNAL "")
# Compile-only flags per CPU. Cortex-M0 (Thumb-1: 8 low registers): GCC 12's register allocator
# with the priority colouring over one region spills less in the unrolled Q15 step than its default
# (Chaitin-Briggs, mixed regions); measured by bench/firmware.cmake, figures in docs/firmware.md.
# Every M0 object gets them, the soft-float build of the float core too.
set(HOVERLAB_TUNE_m4f "" CACHE INTERNAL "")
set(HOVERLAB_TUNE_m0 -fira-algorithm=priority -fira-region=one CACHE INTERNAL "")
set(HOVERLAB_LD_m4f ${CMAKE_CURRENT_SOURCE_DIR}/targets/mps2_an386.ld CACHE INTERNAL "")
set(HOVERLAB_LD_m0 ${CMAKE_CURRENT_SOURCE_DIR}/targets/microbit.ld CACHE INTERNAL "")
set(HOVERLAB_MACHINE_m4f mps2-an386 CACHE INTERNAL "")
set(HOVERLAB_MACHINE_m0 microbit CACHE INTERNAL "")
set(HOVERLAB_CROSS_COMMON -O2 -g -ffunction-sections -fdata-sections -I${CMAKE_SOURCE_DIR} CACHE INTERNAL "")
set(HOVERLAB_CROSS_CFLAGS -std=c99 -ffreestanding -Wall -Wextra -Werror -Wdouble-promotion -Wfloat-equal CACHE INTERNAL "")
hoverlab_write_pil_toolchain(1)
if(NOT HOVERLAB_BUILD_FIRMWARE_TARGETS)
  set(HOVERLAB_FIRMWARE_IMAGES_BUILT OFF CACHE INTERNAL "")
  return()
endif()

# hoverlab_cross_image(NAME CPU m4f|m0 GAINS DIR SOURCES ... [EXTRA_FLAGS ...] [NOT_ALL]):
# compiles each source with the cross compiler invoked directly (the host
# toolchain is untouched) and links NAME.elf with the CPU's linker script,
# the shared start-up code and newlib (nano) + libgcc. Also writes NAME.map
# and, per object, GCC's .su stack-usage files.
function(hoverlab_cross_image name)
  cmake_parse_arguments(ARG "NOT_ALL" "CPU;GAINS" "SOURCES;EXTRA_FLAGS" ${ARGN})
  set(dir ${CMAKE_BINARY_DIR}/firmware-images/${name})
  set(cpu ${HOVERLAB_CPU_${ARG_CPU}})
  set(objects)
  set(sources ${ARG_SOURCES} ${CMAKE_SOURCE_DIR}/firmware/targets/startup.c ${CMAKE_SOURCE_DIR}/firmware/targets/semihost.c)
  foreach(src ${sources})
    get_filename_component(stem ${src} NAME_WE)
    set(obj ${dir}/${stem}.o)
    if(src MATCHES "\\.c$")
      set(compiler ${HOVERLAB_ARM_GCC})
      set(lang_flags ${HOVERLAB_CROSS_CFLAGS})
    else()
      set(compiler ${HOVERLAB_ARM_GXX})
      set(lang_flags ${HOVERLAB_FIRMWARE_FLAGS})
    endif()
    set(include_flags)
    if(ARG_GAINS)
      # The core is specialised on the header's dimensions (firmware/core_dimensions.h).
      set(include_flags -I${ARG_GAINS} -DHL_CORE_DIMENSIONS_FROM_GAINS)
    endif()
    add_custom_command(OUTPUT ${obj}
      COMMAND ${CMAKE_COMMAND} -E make_directory ${dir}
      COMMAND ${compiler} ${cpu} ${HOVERLAB_TUNE_${ARG_CPU}} ${HOVERLAB_CROSS_COMMON} ${lang_flags} ${include_flags} ${ARG_EXTRA_FLAGS}
              -fstack-usage -c ${src} -o ${obj}
      DEPENDS ${src} hoverlab_firmware_gains ${CMAKE_SOURCE_DIR}/firmware/hl_controller.h ${CMAKE_SOURCE_DIR}/firmware/core_dimensions.h
              ${CMAKE_SOURCE_DIR}/firmware/hl_controller_fixed.h ${CMAKE_SOURCE_DIR}/firmware/core_math.h
              ${CMAKE_SOURCE_DIR}/firmware/mixer_core.h ${CMAKE_SOURCE_DIR}/firmware/compiler_tricks.h
              ${CMAKE_SOURCE_DIR}/firmware/step_gate.h
      IMPLICIT_DEPENDS CXX ${src}
      WORKING_DIRECTORY ${dir}
      COMMENT "arm-none-eabi ${ARG_CPU} ${stem}"
      VERBATIM)
    list(APPEND objects ${obj})
  endforeach()
  add_custom_command(OUTPUT ${dir}/${name}.elf
    COMMAND ${HOVERLAB_ARM_GCC} ${cpu} -nostartfiles -T ${HOVERLAB_LD_${ARG_CPU}} -Wl,--gc-sections
            -Wl,-Map=${dir}/${name}.map --specs=nano.specs ${objects} -lgcc -o ${dir}/${name}.elf
    DEPENDS ${objects} ${HOVERLAB_LD_${ARG_CPU}}
    COMMENT "link ${name}.elf"
    VERBATIM)
  if(ARG_NOT_ALL)
    add_custom_target(${name} DEPENDS ${dir}/${name}.elf)
  else()
    add_custom_target(${name} ALL DEPENDS ${dir}/${name}.elf)
  endif()
  set(HOVERLAB_IMAGE_${name} ${dir}/${name}.elf CACHE INTERNAL "")
endfunction()

set(hl_core ${HOVERLAB_FIRMWARE_CORE_SOURCES} ${CMAKE_CURRENT_SOURCE_DIR}/fixed_input.cpp)
hoverlab_cross_image(hoverlab_selftest_m4f_float CPU m4f GAINS ${hl_gains_root}/float
  SOURCES ${hl_core} ${CMAKE_CURRENT_SOURCE_DIR}/targets/selftest.cpp)
hoverlab_cross_image(hoverlab_selftest_m0_q15 CPU m0 GAINS ${hl_gains_root}/q15
  SOURCES ${hl_core} ${CMAKE_CURRENT_SOURCE_DIR}/targets/selftest.cpp)
hoverlab_cross_image(hoverlab_selftest_m0_q31 CPU m0 GAINS ${hl_gains_root}/q31
  SOURCES ${hl_core} ${CMAKE_CURRENT_SOURCE_DIR}/targets/selftest.cpp)
