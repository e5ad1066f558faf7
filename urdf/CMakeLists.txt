file(GLOB SAFEHULL_URDF_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(safehull_urdf ${SAFEHULL_URDF_SOURCES})
add_library(safehull::urdf ALIAS safehull_urdf)
set_target_properties(safehull_urdf PROPERTIES EXPORT_NAME urdf)
target_include_directories(safehull_urdf PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(safehull_urdf PUBLIC safehull_core safehull_decomposition
  PRIVATE tinyxml2::tinyxml2 fcl Threads::Threads)
safehull_warnings(safehull_urdf)
install(TARGETS safehull_urdf EXPORT safehullTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
