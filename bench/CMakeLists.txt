find_package(benchmark REQUIRED)
find_package(meshoptimizer REQUIRED)
# One executable per bench_*.cpp; they read ../shared/data (or $SAFEHULL_SHARED_DATA).
file(GLOB SAFEHULL_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
foreach(source ${SAFEHULL_BENCH_SOURCES})
  get_filename_component(name ${source} NAME_WE)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE safehull_core safehull_decomposition safehull_urdf
    benchmark::benchmark meshoptimizer::meshoptimizer)
  target_compile_definitions(${name} PRIVATE
    SAFEHULL_SHARED_DATA_DEFAULT="${PROJECT_SOURCE_DIR}/../shared/data")
  safehull_warnings(${name})
endforeach()
