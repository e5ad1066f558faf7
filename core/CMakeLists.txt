file(GLOB SAFEHULL_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(safehull_core ${SAFEHULL_CORE_SOURCES})
add_library(safehull::core ALIAS safehull_core)
set_target_properties(safehull_core PROPERTIES EXPORT_NAME core OUTPUT_NAME safehull_core)
target_include_directories(safehull_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(safehull_core PUBLIC Eigen3::Eigen PRIVATE assimp::assimp Threads::Threads)
safehull_warnings(safehull_core)
install(TARGETS safehull_core EXPORT safehullTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
