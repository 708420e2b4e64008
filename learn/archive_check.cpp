#include "learn/archive_check.h"

#include <zip.h>

#include <filesystem>
#include <memory>
#include <system_error>
#include <vector>

#include "core/error.h"

namespace gradnav::learn {

namespace {

constexpr zip_int64_t kMaxRecords = 1 << 20;  // a checkpoint has a few hundred
constexpr std::size_t kChunk = 1 << 16;       // records are read (and inflated) in pieces of this size

struct Discard {
  void operator()(zip_t* z) const { zip_discard(z); }  // read only: nothing to write back
};
struct Close {
  void operator()(zip_file_t* f) const { zip_fclose(f); }
};

[[noreturn]] void corrupted(const std::string& path, const std::string& why) {
  throw Error(path + ": corrupted checkpoint (" + why + ")");
}

std::string message_of(int code) {
  zip_error_t e;
  zip_error_init_with_code(&e, code);
  const std::string s = zip_error_strerror(&e);
  zip_error_fini(&e);
  return s;
}

}  // namespace

void check_archive(const std::string& path) {
  std::error_code ec;
  (void)std::filesystem::file_size(path, ec);  // a clear reason for a missing file or a directory
  if (ec) throw Error(path + ": cannot read checkpoint (" + ec.message() + ")");
  // ZIP_CHECKCONS: every local header must match its directory entry and the records must lie before the
  // directory, which must end where the end record says.
  int code = 0;
  const std::unique_ptr<zip_t, Discard> zip(zip_open(path.c_str(), ZIP_RDONLY | ZIP_CHECKCONS, &code));
  if (!zip) {
    if (code == ZIP_ER_OPEN) throw Error(path + ": cannot read checkpoint (" + message_of(code) + ")");
    corrupted(path, message_of(code));
  }
  const zip_int64_t records = zip_get_num_entries(zip.get(), 0);
  if (records > kMaxRecords) corrupted(path, std::to_string(records) + " records");
  std::vector<char> buf(kChunk);
  for (zip_int64_t k = 0; k < records; ++k) {
    zip_stat_t st;
    if (zip_stat_index(zip.get(), zip_uint64_t(k), 0, &st) != 0)
      corrupted(path, "directory entry " + std::to_string(k) + ": " + zip_strerror(zip.get()));
    const std::string name = "record '" + std::string((st.valid & ZIP_STAT_NAME) ? st.name : "") + "'";
    // LibTorch's reader inflates no other method.
    if (st.comp_method != ZIP_CM_STORE && st.comp_method != ZIP_CM_DEFLATE)
      corrupted(path, name + ": compression method " + std::to_string(st.comp_method));
    // libzip checks the CRC-32 and the size once a record has been read to its end.
    const std::unique_ptr<zip_file_t, Close> f(zip_fopen_index(zip.get(), zip_uint64_t(k), 0));
    if (!f) corrupted(path, name + ": " + zip_strerror(zip.get()));
    const std::string wrong_size = name + " does not inflate to its " + std::to_string(st.size) + " bytes";
    zip_uint64_t total = 0;
    for (zip_int64_t got; (got = zip_fread(f.get(), buf.data(), buf.size())) != 0;) {
      if (got < 0) {
        const bool crc = zip_error_code_zip(zip_file_get_error(f.get())) == ZIP_ER_CRC;
        corrupted(path, name + ": " + (crc ? "CRC-32 mismatch" : zip_file_strerror(f.get())));
      }
      total += zip_uint64_t(got);
      // Stop at the first piece past the directory's size: a corrupted deflate stream may expand without end.
      if (total > st.size) corrupted(path, wrong_size);
    }
    if (total != st.size) corrupted(path, wrong_size);
  }
}

}  // namespace gradnav::learn
