# Cross-module and end-to-end tests: tests/*_test.cpp in one executable. They may run the
# armeye CLI ($<TARGET_FILE:armeye>, as ARMEYE_CLI) and other built programs.
file(GLOB integration_sources CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp")
if(integration_sources AND ARMEYE_BUILD_TESTS)
  set(libs armeye_core armeye_io)
  foreach(lib armeye_perception armeye_sim armeye_protocols armeye_drivers armeye_daemon)
    if(TARGET ${lib})
      list(APPEND libs ${lib})
    endif()
  endforeach()
  armeye_test(armeye_integration_tests SOURCES ${integration_sources} DEPS ${libs})
  add_dependencies(armeye_integration_tests armeye)
  target_compile_definitions(armeye_integration_tests PRIVATE ARMEYE_CLI="$<TARGET_FILE:armeye>")
endif()

# Boykov-Kolmogorov's libmaxflow (GPL) is a test peer of the segmentation max-flow: linked into
# the integration tests only, never into a product library or the CLI.
if(TARGET armeye_integration_tests)
  pkg_check_modules(BK_MAXFLOW REQUIRED IMPORTED_TARGET maxflow)
  target_link_libraries(armeye_integration_tests PRIVATE PkgConfig::BK_MAXFLOW)
endif()

# libFuzzer targets (clang, -DARMEYE_FUZZ=ON): tests/fuzz.
if(ARMEYE_FUZZ)
  add_subdirectory(fuzz)
endif()
