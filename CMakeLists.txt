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

find_package(Python 3.10 REQUIRED COMPONENTS Interpreter Development.Module)
execute_process(
  COMMAND "${Python_EXECUTABLE}" -m nanobind --cmake_dir
  OUTPUT_VARIABLE nanobind_ROOT
  OUTPUT_STRIP_TRAILING_WHITESPACE)
find_package(nanobind CONFIG REQUIRED)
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

# hybridnn.core.native: the binding (Eigen and nanobind only) and the two sources on Pinocchio,
# each its own translation unit.
nanobind_add_module(native NB_STATIC NOMINSIZE hybridnn/core/bindings.cpp hybridnn/core/plant_step.cpp
                    hybridnn/core/controller_step.cpp)
# Pinocchio's headers and its default library; PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION takes
# the algorithms the library instantiates instead of compiling them here.
target_link_libraries(native PRIVATE pinocchio::pinocchio_headers
                      $<TARGET_FILE:pinocchio::pinocchio_default>)
target_compile_definitions(native PRIVATE PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION
                           HYBRIDNN_PINOCCHIO_VERSION="${pinocchio_VERSION}")
target_compile_options(native PRIVATE -O2)
# The pin wheel's libraries beside this package (site-packages/cmeel.prefix/lib); an editable
# install finds them loaded already (hybridnn.core imports pinocchio first).
set_target_properties(native PROPERTIES INSTALL_RPATH "$ORIGIN/../../cmeel.prefix/lib")
install(TARGETS native LIBRARY DESTINATION hybridnn/core)
