cmake_minimum_required(VERSION 3.22)
project(aldmp VERSION 0.1.0 LANGUAGES C CXX
        DESCRIPTION "Arc-length dynamic movement primitives (Ude et al., IROS 2016), real time")

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
# compile_commands.json in every build folder: scripts/tidy.sh runs clang-tidy with its flags.
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(ALDMP_STRICT "Treat compiler warnings as errors" OFF)
option(ALDMP_SANITIZE "Build with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)
option(ALDMP_BUILD_TESTS "Build the tests" ON)
option(ALDMP_BUILD_BENCH "Build the benchmarks" ON)
option(ALDMP_BUILD_LCM "Build the LCM types, the daemon and the LCM client commands" ON)
# The Python package's extension module (python/, docs/python.md); pyproject.toml turns it on.
option(ALDMP_BUILD_PYTHON "Build the Python extension module aldmp._core" OFF)

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(AldmpWarnings)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(SUNDIALS 6 REQUIRED COMPONENTS arkode cvode nvecserial)
find_package(yaml-cpp REQUIRED)
if(NOT TARGET yaml-cpp::yaml-cpp)
  add_library(yaml-cpp::yaml-cpp ALIAS yaml-cpp)
endif()
find_package(Threads REQUIRED)

include(GNUInstallDirs)
add_subdirectory(src)
if(ALDMP_BUILD_LCM)
  # LCM comes from the PyPI wheel in the project venv (scripts/setup.sh); its prefix is the
  # venv's site-packages. An explicit CMAKE_PREFIX_PATH or lcm_DIR wins.
  file(GLOB _aldmp_venv_lcm LIST_DIRECTORIES true
       "${PROJECT_SOURCE_DIR}/.venv/lib/python3*/site-packages/lib/lcm/cmake")
  find_package(lcm 1.5 REQUIRED HINTS ${_aldmp_venv_lcm})
  include(${LCM_USE_FILE})
  # Installed programs run with nothing else set: the wheel's liblcm (found here) is installed
  # beside them in lib/aldmp, under its soname, and their install RPATH names that folder
  # (docs/daemon.md, "Installing"). A private folder: no clash with another LCM in lib/.
  get_target_property(_aldmp_lcm_configs lcm IMPORTED_CONFIGURATIONS)
  list(GET _aldmp_lcm_configs 0 _aldmp_lcm_config)
  get_target_property(_aldmp_lcm_file lcm IMPORTED_LOCATION_${_aldmp_lcm_config})
  get_target_property(_aldmp_lcm_soname lcm IMPORTED_SONAME_${_aldmp_lcm_config})
  install(PROGRAMS ${_aldmp_lcm_file} DESTINATION ${CMAKE_INSTALL_LIBDIR}/aldmp
          RENAME ${_aldmp_lcm_soname})
  set(ALDMP_PROGRAM_INSTALL_RPATH "$ORIGIN/../${CMAKE_INSTALL_LIBDIR}/aldmp")
  add_subdirectory(lcmtypes)
endif()
add_subdirectory(tools)
if(ALDMP_BUILD_LCM)
  add_subdirectory(executive)
  add_subdirectory(daemon)
endif()
add_subdirectory(examples)
if(ALDMP_BUILD_PYTHON)
  add_subdirectory(python)
endif()

if(ALDMP_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
if(ALDMP_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()
