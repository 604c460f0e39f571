#include "io/jpeg_data.h"

#include <csetjmp>
#include <cstdio>  // jpeglib.h needs FILE
#include <jerror.h>
#include <jpeglib.h>

namespace meshcap {

namespace {

struct ErrorManager {
  jpeg_error_mgr base;  // first: libjpeg hands back a pointer to it
  std::jmp_buf jump;
  bool damaged = false;
  char message[JMSG_LENGTH_MAX] = "";
  const unsigned char* begin = nullptr;  // the file's bytes
};

void OnError(j_common_ptr info) {
  auto* manager = reinterpret_cast<ErrorManager*>(info->err);
  (*info->err->format_message)(info, manager->message);
  std::longjmp(manager->jump, 1);
}

// Zero bytes just before the end-of-image marker: padding some cameras and MJPEG dumps write
// after whole data, which libjpeg reports as extraneous. At the warning the source has just
// read the marker.
bool PaddingBeforeEnd(j_common_ptr info) {
  const jpeg_error_mgr& err = *info->err;
  if (err.msg_parm.i[1] != 0xD9) return false;
  const j_decompress_ptr decompress = reinterpret_cast<j_decompress_ptr>(info);
  const JOCTET* end = decompress->src->next_input_byte - 2;  // at FF D9
  const auto* manager = reinterpret_cast<const ErrorManager*>(info->err);
  const long count = err.msg_parm.i[0];
  if (count <= 0 || end - count < manager->begin) return false;
  for (const JOCTET* b = end - count; b < end; ++b)
    if (*b != 0) return false;
  return true;
}

bool DamagesPixels(j_common_ptr info) {
  switch (info->err->msg_code) {
    case JWRN_EXTRANEOUS_DATA:  // what overwritten entropy-coded bytes show as
      return !PaddingBeforeEnd(info);
    case JWRN_BOGUS_PROGRESSION:
    case JWRN_HIT_MARKER:
    case JWRN_HUFF_BAD_CODE:
    case JWRN_JPEG_EOF:
    case JWRN_MUST_RESYNC:
      return true;
    default:
      return false;
  }
}

void OnMessage(j_common_ptr info, int level) {
  auto* manager = reinterpret_cast<ErrorManager*>(info->err);
  if (level >= 0 || manager->damaged || !DamagesPixels(info)) return;
  manager->damaged = true;
  (*info->err->format_message)(info, manager->message);
}

// libjpeg's "Corrupt JPEG data: x" as "corrupt JPEG data: x"; its other texts in brackets.
std::string Lowered(const char* message) {
  static const std::string kCorrupt = "Corrupt JPEG data";
  std::string text = message;
  if (text.rfind(kCorrupt, 0) == 0) return "corrupt JPEG data" + text.substr(kCorrupt.size());
  return "damaged JPEG (" + text + ")";
}

}  // namespace

bool JpegDataIsWhole(const std::vector<unsigned char>& bytes, std::string* problem) {
  jpeg_decompress_struct info{};  // mem null: destroy is safe before create finishes
  ErrorManager manager;
  manager.begin = bytes.data();
  info.err = jpeg_std_error(&manager.base);
  manager.base.error_exit = OnError;
  manager.base.emit_message = OnMessage;
  // Before anything libjpeg may fail in (its create too); nothing with a destructor lives
  // between here and the calls that may jump back.
  if (setjmp(manager.jump)) {
    jpeg_destroy_decompress(&info);
    *problem = "cannot decode (" + std::string(manager.message) + ")";
    return false;
  }
  jpeg_create_decompress(&info);
  jpeg_mem_src(&info, bytes.data(), static_cast<unsigned long>(bytes.size()));
  jpeg_read_header(&info, TRUE);
  jpeg_read_coefficients(&info);
  jpeg_finish_decompress(&info);
  jpeg_destroy_decompress(&info);
  if (manager.damaged) *problem = Lowered(manager.message);
  return !manager.damaged;
}

}  // namespace meshcap
