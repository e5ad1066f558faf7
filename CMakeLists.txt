cmake_minimum_required(VERSION 3.16)
project(safehull VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(SAFEHULL_BUILD_TESTS "Build the Catch2 tests" ON)
option(SAFEHULL_BUILD_BENCH "Build the benchmarks (Google Benchmark, meshoptimizer)" OFF)
option(SAFEHULL_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(assimp REQUIRED)
find_package(Qhull REQUIRED)
find_package(tinyxml2 REQUIRED)
find_package(fcl REQUIRED)
find_package(Threads REQUIRED)

if(SAFEHULL_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=address,undefined)
endif()

# Warnings as errors on our own code only (never on the dependencies' headers).
function(safehull_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Werror)
endfunction()

add_subdirectory(core)
add_subdirectory(decomposition)
add_subdirectory(urdf)
add_subdirectory(tools)

if(SAFEHULL_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(SAFEHULL_BUILD_BENCH)
  add_subdirectory(bench)
endif()

install(EXPORT safehullTargets NAMESPACE safehull:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/safehull)
configure_package_config_file(cmake/safehullConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/safehullConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/safehull)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/safehullConfigVersion.cmake
  COMPATIBILITY SameMajorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/safehullConfig.cmake
  ${CMAKE_CURRENT_BINARY_DIR}/safehullConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/safehull)
