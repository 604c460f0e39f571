// A Python progress callable as a ProgressCallback, for calls made with the GIL released.
#pragma once

#include <pybind11/pybind11.h>

#include <optional>

#include "util/progress.h"

namespace meshcap::python {

// progress(dict(stage, camera, frame, fraction)) -> None/True to go on, False to cancel. The
// callback takes the GIL only for the call; a Python exception inside it cancels the run and is
// kept in *error for the caller to re-raise (RethrowIfCallbackFailed).
inline ProgressCallback WrapProgress(const pybind11::object& progress,
                                     std::optional<pybind11::error_already_set>* error) {
  if (progress.is_none()) return {};
  return [progress, error](const Progress& p) {
    pybind11::gil_scoped_acquire acquire;
    try {
      pybind11::object answer = progress(pybind11::dict(
          pybind11::arg("stage") = p.stage, pybind11::arg("camera") = p.camera,
          pybind11::arg("frame") = p.frame, pybind11::arg("fraction") = p.fraction));
      return answer.is_none() || answer.cast<bool>();
    } catch (pybind11::error_already_set& e) {
      error->emplace(std::move(e));
      return false;
    }
  };
}

}  // namespace meshcap::python
