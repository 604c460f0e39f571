# meshcap._core: the bindings, one Bind<Module>() per C++ module, combined in module.cc.
file(GLOB binding_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
pybind11_add_module(_core MODULE ${binding_sources})
target_link_libraries(_core PRIVATE meshcap)
# The add-on staging folder (build/addon/meshcap) receives the module; see addon/CMakeLists.txt.
set_target_properties(_core PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/addon/meshcap)
