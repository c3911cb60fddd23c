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
configure_file("${CMAKE_SOURCE_DIR}/systemd/armeyed.service" "${CMAKE_CURRENT_BINARY_DIR}/armeyed.service" @ONLY)
install(FILES "${CMAKE_CURRENT_BINARY_DIR}/armeyed.service"
        DESTINATION "${CMAKE_INSTALL_PREFIX}/lib/systemd/system")
install(FILES "${CMAKE_SOURCE_DIR}/configs/cyclonedds-loopback.xml" DESTINATION "${CMAKE_INSTALL_SYSCONFDIR}/armeye")
foreach(cfg sim.yaml daemon.yaml)
  if(EXISTS "${CMAKE_SOURCE_DIR}/configs/${cfg}")
    install(FILES "${CMAKE_SOURCE_DIR}/configs/${cfg}" DESTINATION "${CMAKE_INSTALL_SYSCONFDIR}/armeye")
  endif()
endforeach()
if(EXISTS "${CMAKE_SOURCE_DIR}/configs/scenes")
  install(DIRECTORY "${CMAKE_SOURCE_DIR}/configs/scenes" DESTINATION "${CMAKE_INSTALL_DATADIR}/armeye")
endif()
