import os
import sys

SOURCE_DIR = os.environ.get("MESHCAP_SOURCE_DIR",
                            os.path.dirname(os.path.dirname(os.path.dirname(__file__))))
SAMPLE = os.path.join(SOURCE_DIR, "blend_samples", "cesium_walk")

# Run from a plain checkout too: the staged add-on (with meshcap._core) lives in build/addon.
_stage = os.path.join(os.environ.get("MESHCAP_BUILD_DIR", os.path.join(SOURCE_DIR, "build")),
                      "addon")
if _stage not in sys.path:
    sys.path.insert(0, _stage)
