# armeye_library(<name> [DEPS ...] [PRIVATE_DEPS ...] [TEST_DEPS ...])
#
# One static library per area: public headers in include/armeye/<area>/, sources in src/,
# unit tests beside the code as src/*_test.cpp, built into <name>_tests and registered with
# CTest. Tests get ARMEYE_SHARED_DATA_DIR and ARMEYE_SOURCE_DIR as compile definitions.
function(armeye_library name)
  cmake_parse_arguments(A "" "" "DEPS;PRIVATE_DEPS;TEST_DEPS" ${ARGN})
  file(GLOB srcs CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp")
  list(FILTER srcs EXCLUDE REGEX "_test\\.cpp$")
  if(NOT srcs)
    message(STATUS "${name}: no sources yet, not built")
    return()
  endif()
  add_library(${name} STATIC ${srcs})
  target_include_directories(${name} PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/include"
                                      PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}/src")
  target_link_libraries(${name} PUBLIC ${A_DEPS} PRIVATE ${A_PRIVATE_DEPS})
  set_target_properties(${name} PROPERTIES POSITION_INDEPENDENT_CODE ON)
  if(ARMEYE_BUILD_TESTS)
    file(GLOB tests CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/src/*_test.cpp")
    if(tests)
      armeye_test(${name}_tests SOURCES ${tests} DEPS ${name} ${A_PRIVATE_DEPS} ${A_TEST_DEPS})
      target_include_directories(${name}_tests PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}/src")
    endif()
  endif()
endfunction()

# armeye_test(<name> SOURCES ... DEPS ...): a GoogleTest executable registered with CTest.
function(armeye_test name)
  cmake_parse_arguments(A "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${A_SOURCES})
  target_link_libraries(${name} PRIVATE ${A_DEPS} GTest::gmock GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    ARMEYE_SHARED_DATA_DIR="${ARMEYE_SHARED_DATA_DIR}"
    ARMEYE_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
    ARMEYE_BINARY_DIR="${CMAKE_BINARY_DIR}")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 120
                       PROPERTIES TIMEOUT 600 LABELS ${name})
endfunction()
