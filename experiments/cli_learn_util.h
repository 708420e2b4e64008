// Helpers shared by the training command families (cli_learn.cpp, cli_experiment.cpp, cli_encoder.cpp): text
// files in and out (core/file_io.h: results written atomically), the training environment a config asks for
// (learn/envs.h) and durations for progress lines, under the command-line namespace.
#pragma once

#include "core/error.h"
#include "core/file_io.h"
#include "learn/envs.h"
#include "learn/train_loop.h"

namespace gradnav::cli {

using learn::fmt_duration;
using learn::make_env;
using learn::make_nav_env;

}  // namespace gradnav::cli
