file(GLOB SAFEHULL_DECOMPOSITION_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(safehull_decomposition ${SAFEHULL_DECOMPOSITION_SOURCES})
add_library(safehull::decomposition ALIAS safehull_decomposition)
set_target_properties(safehull_decomposition PROPERTIES EXPORT_NAME decomposition)
target_include_directories(safehull_decomposition PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(safehull_decomposition PUBLIC safehull_core PRIVATE Qhull::qhull_r)
safehull_warnings(safehull_decomposition)
install(TARGETS safehull_decomposition EXPORT safehullTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
