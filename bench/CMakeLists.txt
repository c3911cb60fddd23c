# armeye_bench: one Google Benchmark binary; each area adds bench/<area>_bench.cpp.
file(GLOB bench_sources CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*_bench.cpp")
list(APPEND bench_sources "${CMAKE_CURRENT_SOURCE_DIR}/bench_main.cpp")
if(bench_sources AND ARMEYE_BUILD_BENCH)
  add_executable(armeye_bench ${bench_sources})
  target_link_libraries(armeye_bench PRIVATE armeye_core armeye_io benchmark::benchmark)
  foreach(lib armeye_perception armeye_sim armeye_protocols armeye_drivers armeye_daemon)
    if(TARGET ${lib})
      target_link_libraries(armeye_bench PRIVATE ${lib})
    endif()
  endforeach()
  target_compile_definitions(armeye_bench PRIVATE
    ARMEYE_SHARED_DATA_DIR="${ARMEYE_SHARED_DATA_DIR}" ARMEYE_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
endif()

# Boykov-Kolmogorov's libmaxflow (GPL): the max-flow peer of bench/seg_bench.cpp, linked into
# armeye_bench only, never into a product library or the CLI.
if(TARGET armeye_bench)
  pkg_check_modules(BK_MAXFLOW REQUIRED IMPORTED_TARGET maxflow)
  target_link_libraries(armeye_bench PRIVATE PkgConfig::BK_MAXFLOW)
endif()
