# ctest runs three kinds of tests (see README, "Tests"):
#   native/<module>/*_test.cc  GoogleTest, one executable per module (mirrors native/)
#   python/test_*.py           pytest on meshcap._core and meshcap.core, without Blender
#   blender/test_*.py          inside a real `blender -b --factory-startup`
find_package(GTest REQUIRED)
include(GoogleTest)

set(MESHCAP_TEST_ENV
    MESHCAP_SOURCE_DIR=${PROJECT_SOURCE_DIR}
    MESHCAP_BUILD_DIR=${PROJECT_BINARY_DIR}
    MESHCAP_ADDON_ZIP=${MESHCAP_ADDON_ZIP}
    MESHCAP_CLI=${PROJECT_BINARY_DIR}/bin/meshcap
    PYTHONPATH=${MESHCAP_ADDON_STAGE}
    PYTHONDONTWRITEBYTECODE=1)

# The report tests read the sample's run in build/report/cesium_walk, written once by the
# fixture report.sample_run; the render test opens it in headless Chromium when installed.
find_program(CHROMIUM_EXECUTABLE chromium)
if(NOT CHROMIUM_EXECUTABLE)
  message(WARNING "chromium not found: the report's render test will be skipped")
endif()
set(MESHCAP_report_TEST_PROPERTIES FIXTURES_REQUIRED report_sample TIMEOUT 300)
add_test(NAME report.sample_run
         COMMAND $<TARGET_FILE:meshcap_cli> run ${PROJECT_SOURCE_DIR}/blend_samples/cesium_walk
                 -o ${PROJECT_BINARY_DIR}/report/cesium_walk -q)
set_tests_properties(report.sample_run PROPERTIES FIXTURES_SETUP report_sample TIMEOUT 600)

file(GLOB native_dirs LIST_DIRECTORIES true ${CMAKE_CURRENT_SOURCE_DIR}/native/*)
foreach(dir IN LISTS native_dirs)
  if(NOT IS_DIRECTORY ${dir})
    continue()
  endif()
  get_filename_component(module ${dir} NAME)
  file(GLOB test_sources CONFIGURE_DEPENDS ${dir}/*_test.cc)
  if(NOT test_sources)
    continue()
  endif()
  add_executable(meshcap_${module}_test ${test_sources})
  target_include_directories(meshcap_${module}_test PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/native)
  target_compile_definitions(meshcap_${module}_test PRIVATE
                             MESHCAP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  target_link_libraries(meshcap_${module}_test PRIVATE meshcap GTest::gtest GTest::gtest_main)
  if(module STREQUAL "report")  # paths as definitions: see the ENVIRONMENT note below
    target_compile_definitions(meshcap_report_test PRIVATE
                               MESHCAP_BUILD_DIR="${PROJECT_BINARY_DIR}"
                               MESHCAP_CLI="$<TARGET_FILE:meshcap_cli>"
                               MESHCAP_CHROMIUM="${CHROMIUM_EXECUTABLE}")
  endif()
  # Module properties first: gtest_discover_tests flattens the ENVIRONMENT list into separate
  # words (only its first variable reaches the tests), which would shift any pair after it.
  gtest_discover_tests(meshcap_${module}_test TEST_PREFIX "${module}." DISCOVERY_TIMEOUT 60
                       PROPERTIES ${MESHCAP_${module}_TEST_PROPERTIES}
                                  ENVIRONMENT "${MESHCAP_TEST_ENV}")
endforeach()

file(GLOB python_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/python/test_*.py)
foreach(test IN LISTS python_tests)
  get_filename_component(name ${test} NAME_WE)
  add_test(NAME python.${name}
           COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider ${test}
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(python.${name} PROPERTIES ENVIRONMENT "${MESHCAP_TEST_ENV}")
endforeach()
# It measures the fit on the sample's own tracking run.
set_tests_properties(python.test_silhouette_fit PROPERTIES FIXTURES_REQUIRED report_sample)

if(BLENDER_EXECUTABLE)
  file(GLOB blender_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/blender/test_*.py)
  foreach(test IN LISTS blender_tests)
    get_filename_component(name ${test} NAME_WE)
    # Each test gets its own, fresh user profile: the add-on is installed there from the zip.
    set(profile ${PROJECT_BINARY_DIR}/blender_profiles/${name})
    add_test(NAME blender.${name}
             COMMAND ${CMAKE_COMMAND} -E env BLENDER_USER_SCRIPTS=${profile}/scripts
                     BLENDER_USER_CONFIG=${profile}/config
                     ${BLENDER_EXECUTABLE} -b --factory-startup --python-exit-code 1
                     --python ${test}
             WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
    set_tests_properties(blender.${name} PROPERTIES ENVIRONMENT "${MESHCAP_TEST_ENV}"
                         TIMEOUT 900)
  endforeach()
else()
  message(WARNING "blender not found: the tests in tests/blender will not run")
endif()

# Blender's real UI under a virtual display: the panel draws, Track shows progress, Esc cancels;
# the screenshot stays in build/ui/meshcap_panel.png as the test's artifact, the step log (and,
# should Blender die, every Python thread's stack) in the test output.
option(MESHCAP_UI_TESTS "Run the Blender UI test under xvfb-run" ON)
find_program(XVFB_RUN xvfb-run)
if(MESHCAP_UI_TESTS AND BLENDER_EXECUTABLE AND XVFB_RUN)
  set(profile ${PROJECT_BINARY_DIR}/blender_profiles/ui)
  # Xvfb keeps its screen in ui/Xvfb_screen0: the test's screenshot reads it, not the GL buffer.
  # xvfb-run splits its -s argument at spaces, so a build path with spaces uses a temp folder.
  set(fbdir ${PROJECT_BINARY_DIR}/ui)
  if(fbdir MATCHES " ")
    string(MD5 build_hash "${PROJECT_BINARY_DIR}")
    set(fbdir /tmp/meshcap_ui_${build_hash})
  endif()
  file(MAKE_DIRECTORY ${PROJECT_BINARY_DIR}/ui)
  add_test(NAME ui.screen_folder COMMAND ${CMAKE_COMMAND} -E make_directory ${fbdir})
  set_tests_properties(ui.screen_folder PROPERTIES FIXTURES_SETUP ui_screen)
  add_test(NAME ui.track_cancel
           COMMAND ${CMAKE_COMMAND} -E env BLENDER_USER_SCRIPTS=${profile}/scripts
                   BLENDER_USER_CONFIG=${profile}/config MESHCAP_UI_OUT=${PROJECT_BINARY_DIR}/ui
                   MESHCAP_UI_FBDIR=${fbdir}
                   ${XVFB_RUN} -a -s "-screen 0 1600x900x24 -fbdir ${fbdir}"
                   ${BLENDER_EXECUTABLE}
                   --factory-startup --enable-event-simulate
                   --python ${CMAKE_CURRENT_SOURCE_DIR}/ui/ui_track_cancel.py
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(ui.track_cancel PROPERTIES ENVIRONMENT "${MESHCAP_TEST_ENV}" TIMEOUT 600
                       FIXTURES_REQUIRED ui_screen)
elseif(MESHCAP_UI_TESTS AND BLENDER_EXECUTABLE)
  message(WARNING "xvfb-run not found (scripts/setup.sh installs it): the UI test will not run")
endif()
