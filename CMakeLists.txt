cmake_minimum_required(VERSION 3.25)
project(armeye VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

option(ARMEYE_BUILD_TESTS "Build the unit and integration tests" ON)
option(ARMEYE_BUILD_BENCH "Build the benchmarks" ON)
set(ARMEYE_SANITIZE "" CACHE STRING "Sanitizers to build with: '', 'address,undefined' or 'thread'")

add_compile_options(-Wall -Wextra -Werror)
if(ARMEYE_SANITIZE)
  # GCC 12 reports false -Wmaybe-uninitialized in libstdc++ (std::regex, std::function) and
  # Eigen when instrumented; the release build keeps the warning as an error.
  add_compile_options(-fsanitize=${ARMEYE_SANITIZE} -fno-sanitize-recover=all -fno-omit-frame-pointer
                      -Wno-maybe-uninitialized)
  add_link_options(-fsanitize=${ARMEYE_SANITIZE})
endif()

# Where tests find ../shared/data (override with -DARMEYE_SHARED_DATA_DIR=...).
set(ARMEYE_SHARED_DATA_DIR "${CMAKE_SOURCE_DIR}/../shared/data" CACHE PATH "The shared real data")
if(NOT EXISTS "${ARMEYE_SHARED_DATA_DIR}" AND EXISTS "/work/shared/data")
  set(ARMEYE_SHARED_DATA_DIR "/work/shared/data" CACHE PATH "The shared real data" FORCE)
endif()

include(GNUInstallDirs)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs calib3d video optflow ximgproc)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Threads REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(MODBUS REQUIRED IMPORTED_TARGET libmodbus)
pkg_check_modules(SYSTEMD REQUIRED IMPORTED_TARGET libsystemd)
find_package(CycloneDDS REQUIRED)
if(ARMEYE_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
endif()
if(ARMEYE_BUILD_BENCH)
  find_package(benchmark REQUIRED)
endif()

include(cmake/armeye.cmake)

# Areas, lowest layer first. An area joins the build by having a CMakeLists.txt.
foreach(area core io perception sim protocols drivers daemon tools tests bench)
  if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/${area}/CMakeLists.txt")
    add_subdirectory(${area})
  endif()
endforeach()
