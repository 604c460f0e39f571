file(GLOB cli_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
add_executable(meshcap_cli ${cli_sources})
set_target_properties(meshcap_cli PROPERTIES OUTPUT_NAME meshcap RUNTIME_OUTPUT_DIRECTORY
                                             ${PROJECT_BINARY_DIR}/bin)
target_link_libraries(meshcap_cli PRIVATE meshcap CLI11::CLI11)
# flow-eval's last place to look for data/middlebury.
target_compile_definitions(meshcap_cli PRIVATE MESHCAP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
