// Whole-file reading and atomic file replacement. The files the project writes whole (scenes, splats,
// trajectories, configs, tables, checkpoints, images) go through write_file_atomic: the content is written to a
// temporary file beside the target (same folder, so the rename stays on one filesystem) and then renamed over
// it, so a reader, or a run killed mid-write, sees the old file or the new one, never part of one.
#pragma once

#include <functional>
#include <string>

namespace gradnav {

// The whole file, bytes as they are. Throws gradnav::Error "<path>: cannot read" when it cannot be read.
std::string read_text(const std::string& path);

// A fresh name beside `target`, unique across threads and processes: <dir>/.tmp.<pid>-<n>-<clock>.<file name>.
// It ends in the target's file name, so writers that pick the format by extension (OpenCV) pick the same one.
std::string temp_path_beside(const std::string& target);

// Calls `write(tmp_path)`, which must create the complete new file there (and throw if it cannot), then renames
// it over `path`. When `write` or the rename fails the temporary file is removed, `path` is left as it was and
// the error propagates; a failed rename is a gradnav::Error naming `path`.
void write_file_atomic(const std::string& path, const std::function<void(const std::string& tmp_path)>& write);

// write_file_atomic for content in memory (text or bytes, written unchanged). Errors name `path`.
void write_text_atomic(const std::string& path, const std::string& content);

}  // namespace gradnav
