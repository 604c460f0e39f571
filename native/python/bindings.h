// One Bind<Module> per C++ module, all called from module.cc (PYBIND11_MODULE(_core)).
#pragma once

#include <pybind11/pybind11.h>

namespace meshcap::python {

void BindUtil(pybind11::module_& m);
void BindCamera(pybind11::module_& m);
void BindIo(pybind11::module_& m);
void BindSilhouette(pybind11::module_& m);
void BindDeform(pybind11::module_& m);
void BindFlow(pybind11::module_& m);
void BindTrack(pybind11::module_& m);
void BindPipeline(pybind11::module_& m);
void BindReport(pybind11::module_& m);

}  // namespace meshcap::python
