# libFuzzer targets for every decoder that takes bytes from outside (clang, -DARMEYE_FUZZ=ON,
# normally with -DARMEYE_SANITIZE=address,undefined). Each fuzz_<name>.cpp is one target; its
# seed inputs are corpus/<name>/ and every input that ever crashed it is kept in
# regressions/<name>/ (run first, on every smoke run).
#
# CTest runs each target for ARMEYE_FUZZ_SMOKE_SECONDS (the CI smoke run); a longer run:
#   build/fuzz/tests/fuzz/fuzz_can_frames -max_total_time=600 build/fuzz/tests/fuzz/work/can_frames \
#     tests/fuzz/corpus/can_frames tests/fuzz/regressions/can_frames
set(ARMEYE_FUZZ_SMOKE_SECONDS 10 CACHE STRING "Seconds each fuzz target runs under CTest")

file(GLOB fuzz_sources CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/fuzz_*.cpp")
foreach(source ${fuzz_sources})
  get_filename_component(target ${source} NAME_WE)
  string(REGEX REPLACE "^fuzz_" "" name ${target})
  add_executable(${target} ${source})
  target_link_libraries(${target} PRIVATE armeye_core armeye_io)
  foreach(lib armeye_protocols armeye_drivers armeye_daemon armeye_dds_msgs)
    if(TARGET ${lib})
      target_link_libraries(${target} PRIVATE ${lib})
    endif()
  endforeach()
  # Internal headers the targets drive: the fake V4L2 device, the DDS codecs.
  target_include_directories(${target} PRIVATE "${CMAKE_SOURCE_DIR}/drivers/src"
                                               "${CMAKE_SOURCE_DIR}/daemon/src")
  target_link_options(${target} PRIVATE -fsanitize=fuzzer)

  set(work "${CMAKE_CURRENT_BINARY_DIR}/work/${name}")
  set(findings "${CMAKE_CURRENT_BINARY_DIR}/findings/${name}")
  file(MAKE_DIRECTORY "${work}" "${findings}")
  set(dirs "${work}")
  foreach(kind corpus regressions)
    if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/${kind}/${name}")
      list(APPEND dirs "${CMAKE_CURRENT_SOURCE_DIR}/${kind}/${name}")
    endif()
  endforeach()
  add_test(NAME fuzz_smoke.${name}
           COMMAND ${target} -max_total_time=${ARMEYE_FUZZ_SMOKE_SECONDS} -rss_limit_mb=2048
                   -timeout=10 -print_final_stats=1 -artifact_prefix=${findings}/ ${dirs})
  set_tests_properties(fuzz_smoke.${name} PROPERTIES LABELS fuzz TIMEOUT 300)
endforeach()

# `cmake --build <dir> --target armeye_fuzz` builds every fuzz target and nothing else.
add_custom_target(armeye_fuzz)
foreach(source ${fuzz_sources})
  get_filename_component(target ${source} NAME_WE)
  add_dependencies(armeye_fuzz ${target})
endforeach()
