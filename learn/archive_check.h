// Integrity check of a checkpoint file before LibTorch reads it (learn/checkpoint_io.h, under every trainer's load
// and read_config_text).
// A checkpoint is a zip archive (LibTorch's PyTorchStreamWriter, stored records). LibTorch 1.13 reads it without
// checking the records' CRC-32, so a flipped bit in a TorchScript code record reaches its script parser, which
// can crash the process (SIGSEGV, found by fuzz/fuzz_checkpoint.cpp). libzip opens the archive with its
// consistency checks (end record, central directory, local headers, bounds) and every record is read through it,
// which checks its size and CRC-32; the first failure throws gradnav::Error "<path>: corrupted checkpoint (...)"
// naming the record. No LibTorch here.
#pragma once

#include <string>

namespace gradnav::learn {

// Throws gradnav::Error unless `path` is a complete zip archive whose records all match their CRC-32. Records
// are stored or deflated (LibTorch deflates some code records; they are inflated, in 64 KiB pieces, to check
// them), other methods are refused; zip64 archives (records or offsets over 4 GiB) are read too.
void check_archive(const std::string& path);

}  // namespace gradnav::learn
