// Whether a JPEG's compressed data is whole. cv::imdecode decodes a JPEG whose data is damaged
// (bytes overwritten, or a cut file that still ends in an end-of-image marker) into an image
// with grey or shifted blocks and only libjpeg's warning on stderr: here that is an error.
#pragma once

#include <string>
#include <vector>

namespace meshcap {

// Decodes the entropy-coded data of the JPEG `bytes` (no inverse DCT, no colour conversion:
// 1.4 ms against a full decode's 2.9 ms at 1004x1004) and returns false with *problem set (e.g.
// "corrupt JPEG data: premature end of data segment") when libjpeg finds the data damaged or
// cannot read it. Warnings that leave the pixels intact (an unknown JFIF revision, an Adobe
// transform code) pass.
bool JpegDataIsWhole(const std::vector<unsigned char>& bytes, std::string* problem);

}  // namespace meshcap
