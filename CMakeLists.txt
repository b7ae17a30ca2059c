cmake_minimum_required(VERSION 3.22)
project(dehp VERSION 0.1.0 LANGUAGES C CXX)

# Release by default: every benchmark and experiment assumes optimised code.
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(DEHP_NATIVE "Tune for this CPU (-march=native); binaries may not run elsewhere" OFF)
option(DEHP_SANITIZE_ADDRESS "Build with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)
option(DEHP_SANITIZE_THREAD "Build with ThreadSanitizer" OFF)
option(DEHP_USE_OPENBLAS "Hand large float GEMMs to OpenBLAS (cblas_sgemm)" ON)
option(DEHP_BUILD_TESTS "Build the test suite" ON)
option(DEHP_BUILD_BENCHMARKS "Build benchmark binaries" ON)
option(DEHP_FUZZ "Build the libFuzzer targets of tests/fuzz (clang; see tools/fuzz.sh)" OFF)

if(DEHP_SANITIZE_ADDRESS AND DEHP_SANITIZE_THREAD)
  message(FATAL_ERROR "DEHP_SANITIZE_ADDRESS and DEHP_SANITIZE_THREAD cannot be combined")
endif()

# Every binary must run on any x86-64-v3 node (AVX2 + FMA) unless told otherwise.
if(DEHP_NATIVE)
  set(DEHP_ARCH_FLAGS -march=native)
elseif(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
  set(DEHP_ARCH_FLAGS -march=x86-64-v3)
else()
  set(DEHP_ARCH_FLAGS "")
endif()

set(DEHP_SANITIZER_FLAGS "")
if(DEHP_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "DEHP_FUZZ needs clang: CC=clang CXX=clang++ (tools/fuzz.sh does this)")
  endif()
  # Coverage for libFuzzer on all our code, with ASan and UBSan; the fuzz
  # targets add -fsanitize=fuzzer (libFuzzer's main) when they link.
  set(DEHP_SANITIZER_FLAGS -fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer
                           -fno-sanitize-recover=undefined)
elseif(DEHP_SANITIZE_ADDRESS)
  set(DEHP_SANITIZER_FLAGS -fsanitize=address,undefined -fno-omit-frame-pointer
                           -fno-sanitize-recover=undefined)
elseif(DEHP_SANITIZE_THREAD)
  set(DEHP_SANITIZER_FLAGS -fsanitize=thread -fno-omit-frame-pointer)
endif()
add_compile_options(${DEHP_ARCH_FLAGS} ${DEHP_SANITIZER_FLAGS})
# Eigen's memory layout depends on the SIMD flags, so code linking our
# libraries must be compiled with the same -march (exported on dehp_common).
add_link_options(${DEHP_SANITIZER_FLAGS})

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Protobuf REQUIRED)
find_package(gRPC CONFIG REQUIRED)
find_package(absl CONFIG REQUIRED)
find_package(mujoco CONFIG REQUIRED)
find_package(Threads REQUIRED)
if(DEHP_USE_OPENBLAS)
  find_package(OpenBLAS CONFIG REQUIRED
               PATHS /usr/lib/x86_64-linux-gnu/openblas-pthread/cmake)
endif()
if(DEHP_BUILD_TESTS)
  find_package(GTest REQUIRED)
endif()
if(DEHP_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
endif()

# Warnings are errors on our code only (generated protobuf code is exempt),
# with the compiler CI uses (GCC); a clang fuzz build only warns.
if(DEHP_FUZZ)
  set(DEHP_WARNINGS -Wall -Wextra)
else()
  set(DEHP_WARNINGS -Wall -Wextra -Werror)
endif()

include(GNUInstallDirs)
set(DEHP_CMAKE_INSTALL_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/dehp)

add_subdirectory(proto)
add_subdirectory(common)
add_subdirectory(actor)
add_subdirectory(learner)
add_subdirectory(tools)

if(DEHP_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(DEHP_FUZZ)
  add_subdirectory(tests/fuzz)
endif()

# Exported package: find_package(dehp) gives dehp::common, dehp::proto, ...
install(EXPORT dehpTargets NAMESPACE dehp:: DESTINATION ${DEHP_CMAKE_INSTALL_DIR})
include(CMakePackageConfigHelpers)
configure_package_config_file(cmake/dehpConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/dehpConfig.cmake
  INSTALL_DESTINATION ${DEHP_CMAKE_INSTALL_DIR})
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/dehpConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/dehpConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/dehpConfigVersion.cmake
        DESTINATION ${DEHP_CMAKE_INSTALL_DIR})
