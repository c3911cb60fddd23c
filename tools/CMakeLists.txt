# The armeye CLI. Each subcommand lives in its own cmd_*.cpp and registers itself (command.hpp).
file(GLOB cmd_sources CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/cmd_*.cpp")
add_executable(armeye armeye.cpp command.cpp ${cmd_sources})
target_link_libraries(armeye PRIVATE armeye_core armeye_io CLI11::CLI11 nlohmann_json::nlohmann_json
                                     yaml-cpp)
foreach(lib armeye_perception armeye_sim armeye_protocols armeye_drivers armeye_daemon)
  if(TARGET ${lib})
    target_link_libraries(armeye PRIVATE ${lib})
  endif()
endforeach()
install(TARGETS armeye RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
