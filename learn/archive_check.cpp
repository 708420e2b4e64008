#include "learn/archive_check.h"

#include <zlib.h>

#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <system_error>
#include <vector>

#include "core/error.h"

namespace gradnav::learn {

namespace {

constexpr std::uint32_t kLocalSig = 0x04034b50, kCentralSig = 0x02014b50, kEndSig = 0x06054b50;
constexpr std::uint32_t kEnd64Sig = 0x06064b50, kLocator64Sig = 0x07064b50;
constexpr std::size_t kEndSize = 22, kCentralSize = 46, kLocalSize = 30, kLocator64Size = 20, kEnd64Size = 56;
constexpr std::uint64_t kMaxRecords = 1u << 20;

std::uint64_t le(const unsigned char* p, int bytes) {
  std::uint64_t v = 0;
  for (int i = bytes - 1; i >= 0; --i) v = (v << 8) | p[i];
  return v;
}

class File {
 public:
  File(const std::string& path, std::uint64_t size) : path_(path), size_(size), in_(path, std::ios::binary) {
    if (!in_) fail("cannot open");
  }
  std::uint64_t size() const { return size_; }
  // Reads n bytes at offset, refusing ranges past the end.
  std::vector<unsigned char> read(std::uint64_t offset, std::uint64_t n, const std::string& what) {
    if (offset > size_ || n > size_ - offset) fail(what + " lies outside the file");
    std::vector<unsigned char> b(static_cast<std::size_t>(n));
    in_.seekg(std::streamoff(offset));
    if (n && !in_.read(reinterpret_cast<char*>(b.data()), std::streamsize(n))) fail("cannot read " + what);
    return b;
  }
  // CRC-32 of the record's uncompressed bytes: `csize` bytes at `offset`, stored (method 0) or deflated
  // (method 8), which must expand to exactly `usize` bytes.
  std::uint32_t crc(std::uint64_t offset, std::uint64_t csize, std::uint64_t usize, int method,
                    const std::string& name) {
    in_.seekg(std::streamoff(offset));
    std::vector<unsigned char> in(1 << 16), out(1 << 16);
    uLong c = crc32(0L, Z_NULL, 0);
    if (method == 0) {
      for (std::uint64_t n = csize; n > 0;) {
        const std::size_t k = std::size_t(std::min<std::uint64_t>(n, in.size()));
        if (!in_.read(reinterpret_cast<char*>(in.data()), std::streamsize(k))) fail("cannot read a record");
        c = crc32(c, in.data(), uInt(k));
        n -= k;
      }
      return std::uint32_t(c);
    }
    z_stream z{};
    if (inflateInit2(&z, -MAX_WBITS) != Z_OK) fail("cannot start inflating record '" + name + "'");
    std::uint64_t left = csize, produced = 0;
    int rc = Z_OK;
    while (rc != Z_STREAM_END) {
      if (z.avail_in == 0) {
        if (left == 0) break;
        const std::size_t k = std::size_t(std::min<std::uint64_t>(left, in.size()));
        if (!in_.read(reinterpret_cast<char*>(in.data()), std::streamsize(k))) break;
        left -= k;
        z.next_in = in.data();
        z.avail_in = uInt(k);
      }
      z.next_out = out.data();
      z.avail_out = uInt(out.size());
      rc = inflate(&z, Z_NO_FLUSH);
      if (rc != Z_OK && rc != Z_STREAM_END) break;
      const std::size_t got = out.size() - z.avail_out;
      produced += got;
      if (produced > usize) break;  // more than the directory says: corrupted (or a decompression bomb)
      c = crc32(c, out.data(), uInt(got));
    }
    const bool ok = rc == Z_STREAM_END && produced == usize && left == 0 && z.avail_in == 0;
    inflateEnd(&z);
    if (!ok) fail("record '" + name + "' does not inflate to its " + std::to_string(usize) + " bytes");
    return std::uint32_t(c);
  }
  [[noreturn]] void fail(const std::string& why) const { throw Error(path_ + ": corrupted checkpoint (" + why + ")"); }

 private:
  std::string path_;
  std::uint64_t size_;
  std::ifstream in_;
};

struct End {
  std::uint64_t records = 0, cd_offset = 0, cd_size = 0, cd_limit = 0;  // cd_limit: where the CD must end
};

End find_end(File& f) {
  const std::uint64_t size = f.size();
  if (size < kEndSize) f.fail("shorter than a zip directory");
  // The end record is the last 22 bytes plus a comment of up to 64 KiB.
  const std::uint64_t tail = std::min<std::uint64_t>(size, kEndSize + 0xFFFF);
  const std::vector<unsigned char> b = f.read(size - tail, tail, "the end of the archive");
  for (std::uint64_t i = tail - kEndSize + 1; i-- > 0;) {
    const unsigned char* p = b.data() + i;
    if (le(p, 4) != kEndSig || i + kEndSize + le(p + 20, 2) != tail) continue;
    End e;
    const std::uint64_t at = size - tail + i;
    e.records = le(p + 10, 2);
    e.cd_size = le(p + 12, 4);
    e.cd_offset = le(p + 16, 4);
    e.cd_limit = at;
    if (le(p + 4, 2) != 0 || le(p + 6, 2) != 0 || le(p + 8, 2) != e.records) f.fail("a multi-disk archive");
    if (e.records == 0xFFFF || e.cd_size == 0xFFFFFFFFu || e.cd_offset == 0xFFFFFFFFu) {
      if (at < kLocator64Size) f.fail("zip64 locator missing");
      const std::vector<unsigned char> l = f.read(at - kLocator64Size, kLocator64Size, "the zip64 locator");
      if (le(l.data(), 4) != kLocator64Sig) f.fail("zip64 locator missing");
      const std::uint64_t e64 = le(l.data() + 8, 8);
      const std::vector<unsigned char> r = f.read(e64, kEnd64Size, "the zip64 end record");
      if (le(r.data(), 4) != kEnd64Sig || e64 + kEnd64Size > at - kLocator64Size) f.fail("bad zip64 end record");
      e.records = le(r.data() + 32, 8);
      e.cd_size = le(r.data() + 40, 8);
      e.cd_offset = le(r.data() + 48, 8);
      e.cd_limit = e64;
    }
    if (e.records > kMaxRecords) f.fail(std::to_string(e.records) + " records");
    if (e.cd_offset > e.cd_limit || e.cd_size > e.cd_limit - e.cd_offset) f.fail("the directory lies outside the file");
    return e;
  }
  f.fail("no zip end record: truncated or not an archive");
}

}  // namespace

void check_archive(const std::string& path) {
  std::error_code ec;
  const std::uint64_t size = std::filesystem::file_size(path, ec);
  if (ec) throw Error(path + ": cannot read checkpoint (" + ec.message() + ")");
  File f(path, size);
  const End end = find_end(f);
  const std::vector<unsigned char> cd = f.read(end.cd_offset, end.cd_size, "the directory");
  std::size_t pos = 0;
  for (std::uint64_t k = 0; k < end.records; ++k) {
    if (cd.size() - pos < kCentralSize || le(&cd[pos], 4) != kCentralSig)
      f.fail("directory entry " + std::to_string(k) + " is malformed");
    const unsigned char* c = &cd[pos];
    const std::uint64_t method = le(c + 10, 2), crc = le(c + 16, 4);
    std::uint64_t csize = le(c + 20, 4), usize = le(c + 24, 4), offset = le(c + 42, 4);
    const std::size_t nlen = std::size_t(le(c + 28, 2)), xlen = std::size_t(le(c + 30, 2));
    const std::size_t mlen = std::size_t(le(c + 32, 2));
    if (cd.size() - pos - kCentralSize < nlen + xlen + mlen) f.fail("directory entry " + std::to_string(k) + " is cut");
    const std::string name(reinterpret_cast<const char*>(c + kCentralSize), nlen);
    // Zip64 sizes and offset, in this order, for the fields saturated at 0xFFFFFFFF.
    for (std::size_t x = 0; x + 4 <= xlen;) {
      const unsigned char* e = c + kCentralSize + nlen + x;
      const std::size_t id = std::size_t(le(e, 2)), len = std::size_t(le(e + 2, 2));
      if (x + 4 + len > xlen) f.fail("record '" + name + "': malformed extra field");
      if (id == 0x0001) {
        std::size_t at = 4;
        for (std::uint64_t* v : {&usize, &csize, &offset}) {
          if (*v != 0xFFFFFFFFu) continue;
          if (at + 8 > 4 + len) f.fail("record '" + name + "': malformed zip64 field");
          *v = le(e + at, 8);
          at += 8;
        }
      }
      x += 4 + len;
    }
    if (method != 0 && method != 8) f.fail("record '" + name + "': compression method " + std::to_string(method));
    if (method == 0 && csize != usize) f.fail("record '" + name + "': stored with two sizes");
    const std::vector<unsigned char> l = f.read(offset, kLocalSize, "record '" + name + "'");
    if (le(l.data(), 4) != kLocalSig) f.fail("record '" + name + "': no local header");
    const std::uint64_t data = offset + kLocalSize + le(l.data() + 26, 2) + le(l.data() + 28, 2);
    const std::vector<unsigned char> cd_name(c + kCentralSize, c + kCentralSize + nlen);
    if (le(l.data() + 26, 2) != nlen || f.read(offset + kLocalSize, nlen, "record '" + name + "'") != cd_name)
      f.fail("record '" + name + "': local header names another record");
    if (data > end.cd_offset || csize > end.cd_offset - data) f.fail("record '" + name + "' lies outside the data");
    if (f.crc(data, csize, usize, int(method), name) != crc) f.fail("record '" + name + "': CRC-32 mismatch");
    pos += kCentralSize + nlen + xlen + mlen;
  }
}

}  // namespace gradnav::learn
