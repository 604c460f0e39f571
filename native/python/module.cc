#include "io/video_file.h"
#include "python/bindings.h"

PYBIND11_MODULE(_core, m) {
  m.doc() = "MeshCap native core: capture, tracking and Laplacian mesh deformation";
  m.attr("__version__") = MESHCAP_VERSION;
  meshcap::QuietFFmpegLog();  // at import, before MeshCap starts any thread
  meshcap::python::BindUtil(m);
  meshcap::python::BindCamera(m);
  meshcap::python::BindIo(m);
  meshcap::python::BindSilhouette(m);
  meshcap::python::BindDeform(m);
  meshcap::python::BindFlow(m);
  meshcap::python::BindTrack(m);
  meshcap::python::BindPipeline(m);
  meshcap::python::BindReport(m);
}
