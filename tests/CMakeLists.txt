find_package(Catch2 REQUIRED)
include(Catch)

# Real meshes and robots live beside the project in ../shared/data; tests that need them skip,
# saying so, when it is absent. SAFEHULL_SHARED_DATA overrides the location at run time.
set(SAFEHULL_SHARED_DATA_DEFAULT "${PROJECT_SOURCE_DIR}/../shared/data")

# Independent checkers (winding number, brute-force distances, mesh generators): they use the
# Mesh struct only, never the algorithms under test.
file(GLOB SAFEHULL_TEST_SUPPORT_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/support/*.cpp)
add_library(safehull_test_support STATIC ${SAFEHULL_TEST_SUPPORT_SOURCES})
target_include_directories(safehull_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/support)
target_link_libraries(safehull_test_support PUBLIC safehull_core Catch2::Catch2)
target_compile_definitions(safehull_test_support PUBLIC
  SAFEHULL_SHARED_DATA_DEFAULT="${SAFEHULL_SHARED_DATA_DEFAULT}"
  SAFEHULL_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  SAFEHULL_BINARY="$<TARGET_FILE:safehull>")
safehull_warnings(safehull_test_support)

# The sanitizer build skips tests tagged [slow] (Catch2 v2 tags are not ctest labels); a test
# spec would otherwise also list the hidden [.report] tables, which the plain run leaves out.
option(SAFEHULL_SKIP_SLOW_TESTS "Leave out tests tagged [slow]" OFF)
set(SAFEHULL_TEST_SPEC_ARGS)
if(SAFEHULL_SKIP_SLOW_TESTS)
  set(SAFEHULL_TEST_SPEC_ARGS TEST_SPEC "~[slow]~[.]")
endif()
# GCC 12 warns falsely (maybe-uninitialized) inside <regex> of Catch's main at some -O levels.
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/support/catch_main.cpp PROPERTIES
  COMPILE_OPTIONS "-Wno-maybe-uninitialized")

function(safehull_test_module name)
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${name}/*.cpp)
  if(NOT sources)
    return()
  endif()
  add_executable(test_${name} ${sources})
  target_link_libraries(test_${name} PRIVATE safehull_test_support ${ARGN})
  add_dependencies(test_${name} safehull)
  safehull_warnings(test_${name})
  catch_discover_tests(test_${name} WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}
    ${SAFEHULL_TEST_SPEC_ARGS}
    PROPERTIES ENVIRONMENT "SAFEHULL_BINARY=$<TARGET_FILE:safehull>")
endfunction()

safehull_test_module(core safehull_core)
# Core tests also reach the internal minimiser and quadrics.
target_include_directories(test_core PRIVATE ${PROJECT_SOURCE_DIR}/core/src)
safehull_test_module(decomposition safehull_decomposition Qhull::qhull_r fcl)
# The coverage test reaches the internal hull and void search.
target_include_directories(test_decomposition PRIVATE ${PROJECT_SOURCE_DIR}/decomposition/src)
safehull_test_module(urdf safehull_urdf tinyxml2::tinyxml2 fcl)
# The broad-phase test reaches the check's internal bounds.
target_include_directories(test_urdf PRIVATE ${PROJECT_SOURCE_DIR}/urdf/src)
safehull_test_module(cli)
# The JSON escape test calls the CLI's own writer; cli.cpp holds no subcommand, only the shared
# pieces, so it builds alone.
target_sources(test_cli PRIVATE ${PROJECT_SOURCE_DIR}/tools/cli.cpp)
target_include_directories(test_cli PRIVATE ${PROJECT_SOURCE_DIR}/tools)
