# armeye_daemon: armeyed's lifecycle, scan requests, state directory and its DDS interface.
# Files are prefixed: dds_* (Cyclone DDS entities and the ROS 2 message codecs), daemon_*
# (lifecycle, control loop, request queue), config_*, pipeline_* (acquisition and processing
# steps), state_* (scan store), systemd_* (sd_notify, journald).
#
# The ROS 2 message types come from daemon/idl/*.idl through Cyclone's idlc (C), built into
# armeye_dds_msgs. The generated types never appear in armeye_daemon's public headers.
file(GLOB idl_files CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/idl/*.idl")
idlc_generate(TARGET armeye_dds_idl FILES ${idl_files}
              INCLUDES "${CMAKE_CURRENT_SOURCE_DIR}/idl" NO_TYPE_INFO)
add_library(armeye_dds_msgs STATIC)
target_link_libraries(armeye_dds_msgs PRIVATE armeye_dds_idl PUBLIC CycloneDDS::ddsc)
target_include_directories(armeye_dds_msgs PUBLIC "${CMAKE_CURRENT_BINARY_DIR}")
set_target_properties(armeye_dds_msgs PROPERTIES POSITION_INDEPENDENT_CODE ON)

set(daemon_deps armeye_core armeye_io Threads::Threads)
foreach(lib armeye_perception armeye_sim armeye_protocols armeye_drivers)
  if(TARGET ${lib})
    list(APPEND daemon_deps ${lib})
  endif()
endforeach()
armeye_library(armeye_daemon DEPS ${daemon_deps} nlohmann_json::nlohmann_json
               PRIVATE_DEPS armeye_dds_msgs yaml-cpp PkgConfig::SYSTEMD)
if(NOT TARGET armeye_drivers)
  # drivers/ has only headers so far (the JointBus seam and Status): use them directly.
  target_include_directories(armeye_daemon PUBLIC "${CMAKE_SOURCE_DIR}/drivers/include")
endif()

if(NOT EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/armeyed.cpp")
  return()
endif()
add_executable(armeyed armeyed.cpp)
target_link_libraries(armeyed PRIVATE armeye_daemon CLI11::CLI11)
install(TARGETS armeyed RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

# The systemd unit (with the installed paths substituted) and the default configuration.
set(ARMEYED_BIN "${CMAKE_INSTALL_FULL_BINDIR}/armeyed")
set(ARMEYE_CONF_DIR "${CMAKE_INSTALL_FULL_SYSCONFDIR}/armeye")
set(ARMEYE_DOC_DIR "${CMAKE_INSTALL_FULL_DOCDIR}")
configure_file("${CMAKE_SOURCE_DIR}/systemd/armeyed.service" "${CMAKE_CURRENT_BINARY_DIR}/armeyed.service" @ONLY)
install(FILES "${CMAKE_CURRENT_BINARY_DIR}/armeyed.service" DESTINATION lib/systemd/system)
install(FILES "${CMAKE_SOURCE_DIR}/configs/cyclonedds-loopback.xml" DESTINATION "${CMAKE_INSTALL_SYSCONFDIR}/armeye")
# The default configuration the unit starts with: the simulated robot when configs/sim.yaml
# exists, else armeyed's own sections alone.
if(EXISTS "${CMAKE_SOURCE_DIR}/configs/sim.yaml")
  set(default_config "${CMAKE_SOURCE_DIR}/configs/sim.yaml")
else()
  set(default_config "${CMAKE_SOURCE_DIR}/configs/daemon.yaml")
endif()
install(FILES "${default_config}" DESTINATION "${CMAKE_INSTALL_SYSCONFDIR}/armeye" RENAME armeyed.yaml)
# What its relative paths name: the segmentation parameters (and the one-click ones, to point
# daemon.processing.oneclick_params at) and the simulated scenes.
install(FILES "${CMAKE_SOURCE_DIR}/configs/segment_params.yaml" "${CMAKE_SOURCE_DIR}/configs/oneclick_params.yaml"
        DESTINATION "${CMAKE_INSTALL_SYSCONFDIR}/armeye")
if(EXISTS "${CMAKE_SOURCE_DIR}/configs/scenes")
  install(DIRECTORY "${CMAKE_SOURCE_DIR}/configs/scenes" DESTINATION "${CMAKE_INSTALL_SYSCONFDIR}/armeye")
endif()
if(EXISTS "${CMAKE_SOURCE_DIR}/docs/daemon.md")
  install(FILES "${CMAKE_SOURCE_DIR}/docs/daemon.md" DESTINATION "${CMAKE_INSTALL_DOCDIR}")
endif()
file(GLOB shipped_configs "${CMAKE_SOURCE_DIR}/configs/*.yaml")
install(FILES ${shipped_configs} DESTINATION "${CMAKE_INSTALL_DATADIR}/armeye/configs")
if(EXISTS "${CMAKE_SOURCE_DIR}/configs/scenes")
  install(DIRECTORY "${CMAKE_SOURCE_DIR}/configs/scenes" DESTINATION "${CMAKE_INSTALL_DATADIR}/armeye")
endif()

# The integration tests (tests/daemon_*_test.cpp) run armeyed: build it first and tell them where.
function(armeye_daemon_wire_integration_tests)
  if(TARGET armeye_integration_tests AND TARGET armeyed)
    add_dependencies(armeye_integration_tests armeyed)
    target_compile_definitions(armeye_integration_tests PRIVATE ARMEYED="$<TARGET_FILE:armeyed>")
  endif()
endfunction()
cmake_language(DEFER DIRECTORY "${CMAKE_SOURCE_DIR}" CALL armeye_daemon_wire_integration_tests)
