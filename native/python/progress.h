// A Python progress callable as a ProgressCallback, for calls made with the GIL released.
#pragma once

#include <pybind11/pybind11.h>

#include <memory>
#include <optional>

#include "util/progress.h"

namespace meshcap::python {

// The callable behind a shared_ptr whose last owner drops it under the GIL. The core copies
// its ProgressCallback with the GIL released (ProgressReporter's constructor, worker threads);
// a py::object captured by value would change a Python refcount there, without the GIL.
inline std::shared_ptr<const pybind11::object> HoldUnderGil(const pybind11::object& object) {
  return std::shared_ptr<const pybind11::object>(
      new pybind11::object(object), [](const pybind11::object* held) {
        pybind11::gil_scoped_acquire acquire;
        delete held;
      });
}

// progress(dict(stage, camera, frame, fraction)) -> None/True to go on, False to cancel. The
// callback takes the GIL only for the call; a Python exception inside it cancels the run and is
// kept in *error for the caller to re-raise (RethrowIfCallbackFailed).
inline ProgressCallback WrapProgress(const pybind11::object& progress,
                                     std::optional<pybind11::error_already_set>* error) {
  if (progress.is_none()) return {};
  return [held = HoldUnderGil(progress), error](const Progress& p) {
    pybind11::gil_scoped_acquire acquire;
    try {
      pybind11::object answer = (*held)(pybind11::dict(
          pybind11::arg("stage") = p.stage, pybind11::arg("camera") = p.camera,
          pybind11::arg("frame") = p.frame, pybind11::arg("fraction") = p.fraction));
      return answer.is_none() || answer.cast<bool>();
    } catch (pybind11::error_already_set& e) {
      error->emplace(std::move(e));
      return false;
    }
  };
}

// call(ProgressCallback) with the GIL released; a cancellation caused by an exception in the
// Python callback re-raises that exception.
template <typename Call>
auto WithProgress(const pybind11::object& progress, Call call) {
  std::optional<pybind11::error_already_set> callback_error;
  const ProgressCallback callback = WrapProgress(progress, &callback_error);
  try {
    pybind11::gil_scoped_release release;
    return call(callback);
  } catch (const Cancelled&) {
    if (callback_error) throw std::move(*callback_error);
    throw;
  }
}

}  // namespace meshcap::python
