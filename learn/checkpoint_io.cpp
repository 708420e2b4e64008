#include "learn/checkpoint_io.h"

#include <malloc.h>

#include <cstring>
#include <filesystem>
#include <vector>

#include <c10/core/CPUAllocator.h>

#include "learn/archive_check.h"
#include "core/error.h"
#include "core/file_io.h"

namespace gradnav::learn::checkpoint {

namespace {

std::string first_line(const std::string& s) { return s.substr(0, std::min(s.find('\n'), std::size_t(300))); }

// LibTorch 1.13 sizes a loaded tensor's storage from the archive's pickled table, not from the record that holds
// its bytes, so a short record gives a tensor that reads and writes past its allocation (heap corruption; found
// by fuzz/fuzz_checkpoint.cpp). Every tensor taken from a checkpoint is checked against its storage and the
// allocation behind it (malloc_usable_size: exact under ASan; with glibc a record short by less than the
// allocator's rounding passes, and then the tensor stays inside its allocation).
void check_storage(const torch::Tensor& t, const std::string& path, const std::string& what) {
  if (!t.defined() || !t.has_storage() || t.numel() == 0) return;
  const c10::Storage& s = t.storage();
  int64_t last = t.storage_offset(), bytes = 0;
  bool overflow = last < 0;
  for (int64_t d = 0; d < t.dim() && !overflow; ++d) {
    int64_t span = 0;
    overflow = t.stride(d) < 0 || __builtin_mul_overflow(t.size(d) - 1, t.stride(d), &span) ||
               __builtin_add_overflow(last, span, &last);
  }
  overflow = overflow || __builtin_add_overflow(last, int64_t(1), &last) ||
             __builtin_mul_overflow(last, int64_t(t.element_size()), &bytes);
  if (overflow || std::size_t(bytes) > s.nbytes())
    throw Error(path + ": malformed checkpoint (tensor '" + what + "' extends past its storage)");
  // A storage from LibTorch's CPU allocator (posix_memalign; the archive reader allocates records there) is one
  // whole allocation, whose usable size bounds what may be touched.
  const at::DataPtr& p = s.data_ptr();
  if (p.get() == nullptr) throw Error(path + ": malformed checkpoint (tensor '" + what + "' has no data)");
  if (p.get() != p.get_context() || p.get_deleter() != c10::GetCPUAllocator()->raw_deleter()) return;
  const std::size_t usable = malloc_usable_size(p.get());
  if (usable < s.nbytes())
    throw Error(path + ": malformed checkpoint (tensor '" + what + "' has " + std::to_string(usable) +
                " bytes of data for " + std::to_string(s.nbytes()) + ")");
}

torch::Tensor read_tensor(torch::serialize::InputArchive& ar, const std::string& key, const std::string& path) {
  torch::Tensor t;  // a fresh tensor each time: reading into one that holds archive storage cannot resize it
  ar.read(key, t);
  check_storage(t, path, key);
  return t;
}

// Shapes of a module's parameters and buffers, by name (a load must not change them: LibTorch's set_() would).
std::vector<std::pair<std::string, std::vector<int64_t>>> shapes(const torch::nn::Module& m) {
  std::vector<std::pair<std::string, std::vector<int64_t>>> out;
  for (const auto& p : m.named_parameters(true)) out.emplace_back(p.key(), p.value().sizes().vec());
  for (const auto& b : m.named_buffers(true)) out.emplace_back(b.key(), b.value().sizes().vec());
  return out;
}

// The module as loaded: same shapes as before, every tensor within its storage.
void check_loaded(const torch::nn::Module& m, const std::string& key, const std::string& path,
                  const std::vector<std::pair<std::string, std::vector<int64_t>>>& before) {
  if (shapes(m) != before) throw Error(path + ": checkpoint does not match the networks of this configuration ('" +
                                       key + "' has other parameter shapes)");
  for (const auto& p : m.named_parameters(true)) check_storage(p.value(), path, key + "." + p.key());
  for (const auto& b : m.named_buffers(true)) check_storage(b.value(), path, key + "." + b.key());
}

// AdamW's per-parameter state as loaded: the parameter's shape and dtype, within its storage.
void check_loaded(const torch::optim::AdamW& opt, const std::string& key, const std::string& path) {
  int k = 0;
  for (const auto& group : opt.param_groups()) {
    for (const torch::Tensor& param : group.params()) {
      const std::string what = key + " state " + std::to_string(k++);
      const auto it = opt.state().find(c10::guts::to_string(param.unsafeGetTensorImpl()));
      if (it == opt.state().end()) continue;
      const auto* st = dynamic_cast<const torch::optim::AdamWParamState*>(it->second.get());
      if (st == nullptr) throw Error(path + ": malformed checkpoint ('" + what + "' is not an AdamW state)");
      for (const torch::Tensor& t : {st->exp_avg(), st->exp_avg_sq(), st->max_exp_avg_sq()}) {
        if (!t.defined()) continue;
        if (t.sizes() != param.sizes() || t.scalar_type() != param.scalar_type())
          throw Error(path + ": malformed checkpoint ('" + what + "' has shape " + c10::str(t.sizes()) +
                      " for a parameter of shape " + c10::str(param.sizes()) + ")");
        check_storage(t, path, what);
      }
    }
  }
}
}  // namespace

void guarded(const std::string& path, const std::function<void()>& load) {
  try {
    load();
  } catch (const gradnav::Error&) {
    throw;
  } catch (const std::exception& e) {
    throw Error(path + ": not a valid gradnav checkpoint (" + first_line(e.what()) + ")");
  }
}

// ------------------------------------------------------------------------------------------------ Writer

void Writer::module(const std::string& key, const torch::nn::Module& m) {
  torch::serialize::OutputArchive sub;
  m.save(sub);
  ar_.write(key, sub);
}

void Writer::optimizer(const std::string& key, const torch::optim::Optimizer& opt) {
  torch::serialize::OutputArchive sub;
  opt.save(sub);
  ar_.write(key, sub);
}

void Writer::tensor(const std::string& key, const torch::Tensor& t) { ar_.write(key, t); }

void Writer::text(const std::string& key, const std::string& s) {
  torch::Tensor t = torch::empty({int64_t(s.size())}, torch::kUInt8);
  if (!s.empty()) std::memcpy(t.data_ptr<uint8_t>(), s.data(), s.size());
  ar_.write(key, t);
}

void Writer::save(const std::string& path) {
  namespace fs = std::filesystem;
  const fs::path p(path);
  if (p.has_parent_path()) fs::create_directories(p.parent_path());
  write_file_atomic(path, [&](const std::string& tmp) {
    try {
      ar_.save_to(tmp);
    } catch (const std::exception& e) {
      throw Error(path + ": cannot write checkpoint (" + e.what() + ")");
    }
  });
}

// ------------------------------------------------------------------------------------------------ Reader

Reader::Reader(const std::string& path) : path_(path) {
  if (!std::filesystem::exists(path)) throw Error(path + ": checkpoint not found");
  check_archive(path);  // LibTorch does not check the records' CRCs, and a corrupted code record can crash it
  try {
    ar_.load_from(path);
  } catch (const std::exception& e) {
    throw Error(path + ": not a gradnav checkpoint (" + first_line(e.what()) + ")");
  }
}

void Reader::check_dims(int64_t obs, int64_t embedding, int64_t latent, int64_t history, int64_t privileged) {
  const torch::Tensor dims = tensor("dims");
  if (dims.dim() != 1 || dims.numel() != 5)
    throw Error(path_ + ": malformed checkpoint ('dims' has " + std::to_string(dims.numel()) + " entries, expected 5)");
  const int64_t want[5] = {obs, privileged, embedding, latent, history};
  for (int64_t k = 0; k < 5; ++k)
    if (want[k] >= 0 && dims[k].item<int64_t>() != want[k])
      throw Error(path_ + ": checkpoint dimensions (obs, privileged, embedding, latent, history) = " + c10::str(dims) +
                  " do not match this configuration");
}

void Reader::sub_archive(const std::string& key, const std::function<void(torch::serialize::InputArchive&)>& load) {
  try {
    torch::serialize::InputArchive sub;
    ar_.read(key, sub);
    load(sub);
  } catch (const std::exception& e) {
    throw Error(path_ + ": checkpoint does not match the networks of this configuration (" +
                std::string(e.what()).substr(0, 300) + ")");
  }
}

void Reader::module(const std::string& key, torch::nn::Module& m) {
  const auto before = shapes(m);
  sub_archive(key, [&](torch::serialize::InputArchive& sub) { m.load(sub); });
  check_loaded(m, key, path_, before);
}

void Reader::optimizer(const std::string& key, torch::optim::AdamW& opt) {
  sub_archive(key, [&](torch::serialize::InputArchive& sub) { opt.load(sub); });
  check_loaded(opt, key, path_);
}

torch::Tensor Reader::tensor(const std::string& key) { return read_tensor(ar_, key, path_); }

bool Reader::try_tensor(const std::string& key, torch::Tensor* out) {
  torch::Tensor t;
  if (!ar_.try_read(key, t)) return false;
  check_storage(t, path_, key);
  *out = t;
  return true;
}

bool Reader::try_text(const std::string& key, std::string* out) {
  torch::Tensor t;
  if (!try_tensor(key, &t)) return false;
  if (t.scalar_type() != torch::kUInt8 || t.dim() != 1) throw Error(path_ + ": malformed checkpoint ('" + key + "')");
  t = t.contiguous();
  *out = std::string(reinterpret_cast<const char*>(t.data_ptr<uint8_t>()), size_t(t.numel()));
  return true;
}

std::string Reader::text(const std::string& key) {
  std::string s;
  if (!try_text(key, &s)) throw Error(path_ + ": not a gradnav checkpoint (no '" + key + "')");
  return s;
}

}  // namespace gradnav::learn::checkpoint
