# hybridnn's compiled core, built at install by scikit-build-core (pyproject.toml).
#
# Pinocchio, Boost and Eigen come from the wheels the build requires (pin, cmeel-eigen): their
# CMake configs live in the cmeel prefix (`python -m cmeel cmake`), so the core is compiled
# against the very Pinocchio the build environment holds, and records its version: at import,
# a different Pinocchio at run time refuses the core (hybridnn/core/__init__.py) and the NumPy
# reference path runs. Without a C++ compiler the install stops with one line that says so
# (docs/design.md says why); -Ccmake.define.HYBRIDNN_BUILD_CORE=OFF installs the package
# without the core (the reference path then runs, and says so once).
cmake_minimum_required(VERSION 3.18)
project(hybridnn LANGUAGES NONE)

option(HYBRIDNN_BUILD_CORE "Build the compiled core (a C++17 compiler is needed)" ON)

# The URDFs shipped with the package (hybridnn/_robots).
install(DIRECTORY robots/ DESTINATION hybridnn/_robots)

if(NOT HYBRIDNN_BUILD_CORE)
  message(STATUS "hybridnn: the compiled core is not built (HYBRIDNN_BUILD_CORE=OFF)")
  return()
endif()

include(CheckLanguage)
check_language(CXX)
if(NOT CMAKE_CXX_COMPILER)
  message(FATAL_ERROR
    "hybridnn: no C++ compiler found: install g++ or clang++ to build the compiled core, "
    "or install without it with -Ccmake.define.HYBRIDNN_BUILD_CORE=OFF (the slower NumPy path)")
endif()
enable_language(CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

find_package(Python 3.10 REQUIRED COMPONENTS Interpreter)
execute_process(
  COMMAND "${Python_EXECUTABLE}" -m cmeel cmake
  OUTPUT_VARIABLE HYBRIDNN_CMEEL_PREFIX
  OUTPUT_STRIP_TRAILING_WHITESPACE
  ERROR_QUIET
  RESULT_VARIABLE HYBRIDNN_CMEEL_FOUND)
if(NOT HYBRIDNN_CMEEL_FOUND EQUAL 0 OR NOT IS_DIRECTORY "${HYBRIDNN_CMEEL_PREFIX}")
  message(FATAL_ERROR "hybridnn: the pin wheel's prefix was not found (`python -m cmeel cmake`)")
endif()
list(PREPEND CMAKE_PREFIX_PATH "${HYBRIDNN_CMEEL_PREFIX}")
find_package(Eigen3 REQUIRED CONFIG)
find_package(pinocchio REQUIRED CONFIG)
message(STATUS "hybridnn: the core against Pinocchio ${pinocchio_VERSION} (${pinocchio_DIR})")

add_library(hybridnn_core MODULE hybridnn/core/plant_step.cpp hybridnn/core/controller_step.cpp)
# Pinocchio's headers and its default library; PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION takes
# the algorithms the library instantiates instead of compiling them here.
target_link_libraries(hybridnn_core PRIVATE pinocchio::pinocchio_headers
                      $<TARGET_FILE:pinocchio::pinocchio_default>)
target_compile_definitions(hybridnn_core PRIVATE PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION
                           HYBRIDNN_PINOCCHIO_VERSION="${pinocchio_VERSION}")
target_compile_options(hybridnn_core PRIVATE -O2)
set_target_properties(hybridnn_core PROPERTIES PREFIX "" SUFFIX ".so"
                      # the pin wheel's libraries beside this package (site-packages/cmeel.prefix)
                      INSTALL_RPATH "$ORIGIN/../../cmeel.prefix/lib")
install(TARGETS hybridnn_core LIBRARY DESTINATION hybridnn/core)
