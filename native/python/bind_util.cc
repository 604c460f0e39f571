#include "python/bindings.h"
#include "util/error.h"

namespace py = pybind11;

namespace meshcap::python {

void BindUtil(py::module_& m) {
  // std::invalid_argument already maps to ValueError; the project's own errors get types.
  static py::exception<Error> error(m, "Error", PyExc_RuntimeError);
  static py::exception<Cancelled> cancelled(m, "CancelledError", error.ptr());
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const Cancelled& e) {
      cancelled(e.what());
    } catch (const Error& e) {
      error(e.what());
    }
  });
}

}  // namespace meshcap::python
