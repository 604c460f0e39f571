// One Bind<Module> per C++ module, all called from module.cc (PYBIND11_MODULE(_core)).
#pragma once

#include <pybind11/pybind11.h>

#include <string>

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

// A Check() message of run's or track's options with the field it names (run_options.h)
// replaced by its keyword: "threads must be >= 0", as the CLI names the flag.
std::string KeywordMessage(const std::string& message);

}  // namespace meshcap::python
