cmake_minimum_required(VERSION 3.22)
project(MeshCap VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)  # the static core links into the Python module
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(MESHCAP_BUILD_TESTS "Build the GoogleTest/pytest/Blender tests" ON)
option(MESHCAP_BUILD_BENCHMARKS "Build the benchmark programs" ON)

# Debian 12 packages only (scripts/setup.sh installs them).
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs videoio features2d calib3d video
             optflow)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenMesh REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Threads REQUIRED)
# Blender 3.4 on Debian embeds the system Python 3.11: the module must be built against it.
set(Python3_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "Debian's Python, the one Blender embeds")
find_package(Python3 3.11 REQUIRED COMPONENTS Interpreter Development.Module)
set(PYBIND11_FINDPYTHON ON)
find_package(pybind11 CONFIG REQUIRED)

find_program(BLENDER_EXECUTABLE blender)

add_subdirectory(native)
add_subdirectory(addon)

if(MESHCAP_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

if(MESHCAP_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
