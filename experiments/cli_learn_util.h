// Helpers shared by the training command families (cli_learn.cpp, cli_experiment.cpp, cli_encoder.cpp): the
// library's text files in and out (learn/files.h) and the training environment a config asks for (learn/envs.h),
// under the command-line namespace.
#pragma once

#include "learn/envs.h"
#include "learn/files.h"

namespace gradnav::cli {

using learn::fmt_duration;
using learn::make_env;
using learn::make_nav_env;
using learn::read_text;
using learn::write_text_atomic;

}  // namespace gradnav::cli
