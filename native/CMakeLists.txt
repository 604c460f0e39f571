# The core library: one folder per stage of the paper, bottom to top. A module includes only the
# modules listed before it. New .cc files are picked up by the glob (re-run cmake).
set(MESHCAP_MODULES util camera io silhouette feature flow track mesh deform eval report pipeline)

set(MESHCAP_SOURCES)
foreach(module IN LISTS MESHCAP_MODULES)
  file(GLOB module_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${module}/*.cc)
  list(APPEND MESHCAP_SOURCES ${module_sources})
endforeach()

# io/video_file.cc asks libavformat (the FFmpeg that OpenCV's videoio runs on) what OpenCV does not
# pass on: where a video stream starts.
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBAVFORMAT REQUIRED IMPORTED_TARGET libavformat libavutil)

# io/jpeg_data.cc asks libjpeg whether a JPEG's data is whole; cv::imdecode decodes damaged data
# with no error.
find_package(JPEG REQUIRED)

find_library(CHOLMOD_LIBRARY cholmod REQUIRED)
find_path(CHOLMOD_INCLUDE_DIR cholmod.h PATH_SUFFIXES suitesparse REQUIRED)

add_library(meshcap STATIC ${MESHCAP_SOURCES})
target_include_directories(meshcap PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} ${CHOLMOD_INCLUDE_DIR})
target_compile_definitions(meshcap PUBLIC MESHCAP_VERSION="${PROJECT_VERSION}" _USE_MATH_DEFINES)
target_compile_options(meshcap PRIVATE -Wall -Wextra -Wno-unused-parameter)
target_link_libraries(meshcap PUBLIC Eigen3::Eigen ${OpenCV_LIBS} OpenMeshCore OpenMeshTools
                      nlohmann_json::nlohmann_json Threads::Threads ${CHOLMOD_LIBRARY}
                      PRIVATE PkgConfig::LIBAVFORMAT JPEG::JPEG)

add_subdirectory(cli)
add_subdirectory(python)
