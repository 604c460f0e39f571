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
};

void OnError(j_common_ptr info) {
  auto* manager = reinterpret_cast<ErrorManager*>(info->err);
  (*info->err->format_message)(info, manager->message);
  std::longjmp(manager->jump, 1);
}

bool DamagesPixels(int code) {
  switch (code) {
    case JWRN_BOGUS_PROGRESSION:
    case JWRN_EXTRANEOUS_DATA:  // what overwritten entropy-coded bytes show as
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
  if (level >= 0 || manager->damaged || !DamagesPixels(info->err->msg_code)) return;
  manager->damaged = true;
  (*info->err->format_message)(info, manager->message);
}

// libjpeg's "Corrupt JPEG data: x" as "corrupt JPEG data: x"; its other texts after "JPEG: ".
std::string Lowered(const char* message) {
  static const std::string kCorrupt = "Corrupt JPEG data";
  std::string text = message;
  if (text.rfind(kCorrupt, 0) == 0) return "corrupt JPEG data" + text.substr(kCorrupt.size());
  return "damaged JPEG (" + text + ")";
}

}  // namespace

bool JpegDataIsWhole(const std::vector<unsigned char>& bytes, std::string* problem) {
  jpeg_decompress_struct info;
  ErrorManager manager;
  info.err = jpeg_std_error(&manager.base);
  manager.base.error_exit = OnError;
  manager.base.emit_message = OnMessage;
  jpeg_create_decompress(&info);
  // Nothing with a destructor lives between here and the reads that may jump back.
  if (setjmp(manager.jump)) {
    jpeg_destroy_decompress(&info);
    *problem = "cannot decode (" + std::string(manager.message) + ")";
    return false;
  }
  jpeg_mem_src(&info, bytes.data(), static_cast<unsigned long>(bytes.size()));
  jpeg_read_header(&info, TRUE);
  jpeg_read_coefficients(&info);
  jpeg_finish_decompress(&info);
  jpeg_destroy_decompress(&info);
  if (manager.damaged) *problem = Lowered(manager.message);
  return !manager.damaged;
}

}  // namespace meshcap
