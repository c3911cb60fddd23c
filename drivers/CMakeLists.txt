# armeye_drivers: hardware behind narrow interfaces, each with a real and a simulated
# implementation chosen by configuration. Files are prefixed: can_*, canopen_*, modbus_*,
# joints_*, v4l2_*, camera_*, kinematics_*, scanner_*, sim_*.
set(driver_deps armeye_core armeye_io Threads::Threads yaml-cpp PkgConfig::MODBUS)
foreach(lib armeye_protocols armeye_sim armeye_perception)
  if(TARGET ${lib})
    list(APPEND driver_deps ${lib})
  endif()
endforeach()
armeye_library(armeye_drivers DEPS ${driver_deps})
