# Stages the add-on package into build/addon/meshcap (sources + the compiled meshcap._core) and
# zips it into build/meshcap-addon-<version>.zip, installable with Blender's "Install Add-on".
set(MESHCAP_ADDON_STAGE ${PROJECT_BINARY_DIR}/addon CACHE INTERNAL "")
set(MESHCAP_ADDON_ZIP ${PROJECT_BINARY_DIR}/meshcap-addon-${PROJECT_VERSION}.zip CACHE INTERNAL "")

file(GLOB_RECURSE addon_sources CONFIGURE_DEPENDS RELATIVE ${CMAKE_CURRENT_SOURCE_DIR}
     ${CMAKE_CURRENT_SOURCE_DIR}/meshcap/*.py ${CMAKE_CURRENT_SOURCE_DIR}/meshcap/*.toml)
set(staged)
foreach(file IN LISTS addon_sources)
  add_custom_command(
    OUTPUT ${MESHCAP_ADDON_STAGE}/${file}
    COMMAND ${CMAKE_COMMAND} -E copy_if_different ${CMAKE_CURRENT_SOURCE_DIR}/${file}
            ${MESHCAP_ADDON_STAGE}/${file}
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${file})
  list(APPEND staged ${MESHCAP_ADDON_STAGE}/${file})
endforeach()

add_custom_command(
  OUTPUT ${MESHCAP_ADDON_ZIP}
  COMMAND ${CMAKE_COMMAND} -DSTAGE=${MESHCAP_ADDON_STAGE} -DZIP=${MESHCAP_ADDON_ZIP} -P
          ${CMAKE_CURRENT_SOURCE_DIR}/make_zip.cmake
  DEPENDS ${staged} _core ${CMAKE_CURRENT_SOURCE_DIR}/make_zip.cmake
  COMMENT "Packing the Blender add-on ${MESHCAP_ADDON_ZIP}")
add_custom_target(addon_zip ALL DEPENDS ${MESHCAP_ADDON_ZIP})
