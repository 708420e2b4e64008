// Smoke tests of the paper-experiment programs (`gradnav experiment ablation | curriculum | latent-pca |
// trajectories`, experiments/exp_*.cpp) at --budget tiny: the binary of this build tree runs end to end (exit 0)
// and writes its table (table.md, and a table.csv whose rows all have the header's number of columns), its
// figures and the configs it used. Scenes synthesize into $GRADNAV_SCENE_DIR (default <build>/smoke/scenes, the
// cache of the other experiment smoke tests, tests/CMakeLists.txt).
#include "tests/sim/torch_catch.h"

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace fs = std::filesystem;

namespace {

const fs::path kBuild = fs::read_symlink("/proc/self/exe").parent_path().parent_path();
const fs::path kSource = fs::path(GRADNAV_TEST_DATA_DIR).parent_path().parent_path();

std::string read(const fs::path& p) {
  std::ifstream f(p);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

// Cells of one CSV line (quoted cells may hold commas and doubled quotes).
std::vector<std::string> csv_cells(const std::string& line) {
  std::vector<std::string> cells(1);
  bool quoted = false;
  for (std::size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (quoted && c == '"' && i + 1 < line.size() && line[i + 1] == '"') cells.back() += '"', ++i;
    else if (c == '"') quoted = !quoted;
    else if (c == ',' && !quoted) cells.emplace_back();
    else cells.back() += c;
  }
  return cells;
}

// A CSV text's rows without the named column (a wall-clock column that differs between runs), cells joined again.
std::string without_column(const std::string& csv, const std::string& column) {
  std::istringstream f(csv);
  std::string line, all;
  std::getline(f, line);
  const std::vector<std::string> head = csv_cells(line);
  const std::size_t drop = std::size_t(std::find(head.begin(), head.end(), column) - head.begin());
  REQUIRE(drop < head.size());
  while (std::getline(f, line)) {
    std::vector<std::string> c = csv_cells(line);
    c.erase(c.begin() + long(drop));
    for (const std::string& x : c) all += x + ",";
    all += "\n";
  }
  return all;
}

// Runs `gradnav experiment <name> --budget tiny <args>` into `out`, its output into <out>.log; returns the exit
// status (-1: it did not exit).
int experiment_exit(const fs::path& out, const std::string& name, const std::string& args) {
  const fs::path gradnav = kBuild / "experiments" / "gradnav";
  const char* scenes = std::getenv("GRADNAV_SCENE_DIR");
  const std::string scene_dir = scenes && *scenes ? scenes : (kBuild / "smoke" / "scenes").string();
  const std::string cmd = "cd " + kSource.string() + " && GRADNAV_SCENE_DIR=" + scene_dir + " " + gradnav.string() +
                          " experiment " + name + " --budget tiny -q -o " + out.string() + " " + args + " > " +
                          (out.string() + ".log") + " 2>&1";
  const int status = std::system(cmd.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

// The same command again into the same folder (a resumed experiment); requires exit 0.
void rerun_experiment(const fs::path& out, const std::string& name, const std::string& args) {
  const int code = experiment_exit(out, name, args);
  INFO("gradnav experiment " << name << " " << args << "\n" << read(out.string() + ".log"));
  REQUIRE(code == 0);
}

// Runs `gradnav experiment <name> --budget tiny <args>` into a fresh folder; returns the folder.
fs::path run_experiment(const std::string& name, const std::string& args) {
  REQUIRE(fs::exists(kBuild / "experiments" / "gradnav"));  // build the `gradnav` target with the tests
  const fs::path out = fs::temp_directory_path() / ("gradnav_smoke_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(out);
  rerun_experiment(out, name, args);
  return out;
}

// table.md and table.csv exist; the CSV has a header and `min_rows` rows or more, each as wide as the header.
void check_table(const fs::path& out, std::size_t min_rows) {
  REQUIRE(fs::exists(out / "table.md"));
  CHECK(read(out / "table.md").find("| ") != std::string::npos);
  std::ifstream f(out / "table.csv");
  REQUIRE(f);
  std::string line;
  REQUIRE(std::getline(f, line));
  const std::size_t cols = csv_cells(line).size();
  CHECK(cols >= 3);
  std::size_t rows = 0;
  while (std::getline(f, line)) {
    INFO("row " << rows << ": " << line);
    CHECK(csv_cells(line).size() == cols);
    ++rows;
  }
  CHECK(rows >= min_rows);
}

void done(const fs::path& out) {
  std::error_code ec;
  fs::remove_all(out, ec);
  fs::remove(out.string() + ".log", ec);
}

}  // namespace

TEST_CASE("experiment ablation --budget tiny: 2 variants x 1 scene, table, figures, configs", "[experiments][smoke]") {
  const fs::path out = run_experiment("ablation", "--scenes gate_mid --only no_velocity,proposed");
  check_table(out, 2);
  CHECK(read(out / "table.md").find("w/o velocity") != std::string::npos);
  CHECK(fs::exists(out / "top_views_gate_mid.png"));
  CHECK(fs::exists(out / "configs" / "gate_mid__no_velocity.yaml"));
  CHECK(read(out / "configs" / "gate_mid__no_velocity.yaml").find("velocity: false") != std::string::npos);
  CHECK(fs::exists(out / "runs" / "gate_mid" / "proposed" / "eval" / "eval.md"));
  CHECK(read(out / "runs" / "gate_mid" / "proposed" / "eval" / "eval.md").find("closest approach") !=
        std::string::npos);
  // Every drone's path: a header, then each drone's start (step 0) and steps.
  const std::string traj = read(out / "runs" / "gate_mid" / "proposed" / "eval" / "trajectories.csv");
  CHECK(traj.rfind("seed,env,step,x,y,z,speed\n1000,0,0,", 0) == 0);  // the first evaluation seed first
  CHECK(fs::exists(out / "runs" / "gate_mid" / "proposed_seed2" / "summary.yaml"));  // a second training seed
  // The same command again: every training is finished, none runs again, no evaluation is flown again (each is
  // read back from its report), and the table is the same (but for the evaluation's wall-clock column).
  const std::string first = without_column(read(out / "table.csv"), "eval_seconds");
  const fs::path eval = out / "runs" / "gate_mid" / "proposed" / "eval";
  const fs::file_time_type trained = fs::last_write_time(out / "runs" / "gate_mid" / "proposed" / "metrics.csv");
  const fs::file_time_type evaluated = fs::last_write_time(eval / "eval.csv");
  rerun_experiment(out, "ablation", "--scenes gate_mid --only no_velocity,proposed");
  CHECK(fs::last_write_time(out / "runs" / "gate_mid" / "proposed" / "metrics.csv") == trained);
  CHECK(fs::last_write_time(eval / "eval.csv") == evaluated);
  CHECK(without_column(read(out / "table.csv"), "eval_seconds") == first);
  // A record that does not match (another checkpoint, protocol or a damaged file) is evaluated again, to the
  // same table.
  {
    std::ofstream(eval / "evaluated.txt") << "key: another checkpoint\n";
  }
  rerun_experiment(out, "ablation", "--scenes gate_mid --only no_velocity,proposed");
  CHECK(read(out.string() + ".log").find("evaluating again") != std::string::npos);
  CHECK(read(eval / "evaluated.txt").find("key: checkpoint ") != std::string::npos);
  CHECK(without_column(read(out / "table.csv"), "eval_seconds") == first);
  done(out);
}

TEST_CASE("experiment curriculum --budget tiny: a mixture of thirteen gates, evaluated on six", "[experiments][smoke]") {
  const fs::path out = run_experiment("curriculum", "--only proposed,blind");
  check_table(out, 12);  // one row per method and evaluation scene
  const std::string table = read(out / "table.csv");
  for (const char* scene : {"gate_left", "gate_mid", "gate_right", "gate_heldout", "gate_between", "gate_outside"})
    CHECK(table.find(scene) != std::string::npos);
  CHECK(fs::exists(out / "top_views_proposed.png"));
  CHECK(fs::exists(out / "top_views_blind.png"));
  CHECK(read(out / "configs" / "proposed.yaml").find("gate_right") != std::string::npos);  // the mixture's scenes
  CHECK(read(out / "configs" / "blind.yaml").find("none") != std::string::npos);           // the blind control
  // Validation flew each of the thirteen training scenes (4 drones each), pooled.
  CHECK(read(out / "runs" / "proposed" / "validation.csv").find(",52,") != std::string::npos);
  // Rerun: nothing is trained again and the table is the same.
  const fs::file_time_type trained = fs::last_write_time(out / "runs" / "proposed" / "metrics.csv");
  rerun_experiment(out, "curriculum", "--only proposed,blind");
  CHECK(fs::last_write_time(out / "runs" / "proposed" / "metrics.csv") == trained);
  CHECK(read(out / "table.csv") == table);
  done(out);
}

TEST_CASE("experiment curriculum refuses a training mixture that holds a held-out placement", "[experiments][smoke]") {
  const fs::path out = fs::temp_directory_path() / ("gradnav_smoke_heldout_" + std::to_string(::getpid()));
  const std::string args = "--only proposed --set '{scenes: [gate_left, gate_heldout]}'";
  CHECK(experiment_exit(out, "curriculum", args) == 2);  // a gradnav::Error
  const std::string log = read(out.string() + ".log");
  INFO(log);
  CHECK(log.find("gate_heldout, a held-out evaluation scene") != std::string::npos);
  CHECK_FALSE(fs::exists(out / "runs"));  // refused before any training
  done(out);
}

TEST_CASE("experiment algorithms --budget tiny: GRaD-Nav, BPTT and PPO with two training seeds, resumable, sharded",
          "[experiments][smoke]") {
  const std::string args = "--scene gate_mid";
  const fs::path out = run_experiment("algorithms", args);
  check_table(out, 6);  // three algorithms x two training seeds
  for (const char* run : {"shac_seed1", "shac_seed2", "bptt_seed1", "bptt_seed2", "ppo_seed1", "ppo_seed2"}) {
    INFO(run);
    CHECK(fs::exists(out / "runs" / run / "summary.yaml"));
    CHECK(fs::exists(out / "runs" / run / "eval" / "eval.md"));
  }
  CHECK(fs::exists(out / "reward_vs_steps.png"));
  CHECK(fs::exists(out / "levels.csv"));
  CHECK(read(out / "configs" / "ppo_seed2.yaml").find("seed: 2") != std::string::npos);
  // Training time and every other column come from the runs' files: the same command again trains nothing and
  // writes the same table.
  const std::string table = read(out / "table.csv");
  const fs::file_time_type trained = fs::last_write_time(out / "runs" / "ppo_seed1" / "metrics.csv");
  rerun_experiment(out, "algorithms", args);
  CHECK(fs::last_write_time(out / "runs" / "ppo_seed1" / "metrics.csv") == trained);
  CHECK(read(out / "table.csv") == table);
  // Two shards and a collect give the same results (but for the training time, measured anew).
  const fs::path sharded = out.string() + "_sharded";
  fs::remove_all(sharded);
  rerun_experiment(sharded, "algorithms", args + " --shard 0/2");
  CHECK_FALSE(fs::exists(sharded / "table.csv"));
  rerun_experiment(sharded, "algorithms", args + " --shard 1/2");
  rerun_experiment(sharded, "algorithms", args + " --collect");
  CHECK(without_column(read(sharded / "table.csv"), "train_seconds") == without_column(table, "train_seconds"));
  done(sharded);
  done(out);
}

TEST_CASE("experiment latent-pca --budget tiny: trains a policy, PCA of z_t by stage", "[experiments][smoke]") {
  const fs::path out = run_experiment("latent-pca", "--scene gate_mid");
  check_table(out, 3);  // at least the three stages
  CHECK(fs::exists(out / "latent_pca_1_gate_mid.png"));
  CHECK(fs::exists(out / "latent_1_gate_mid.csv"));
  done(out);
}

TEST_CASE("experiment trajectories --budget tiny: trains per scene, speed-coloured top views", "[experiments][smoke]") {
  const fs::path out = run_experiment("trajectories", "--scenes gate_mid");
  check_table(out, 1);
  CHECK(fs::exists(out / "trajectories.png"));
  CHECK(fs::exists(out / "top_view_1_gate_mid.png"));
  done(out);
}

TEST_CASE("gradnav train with validation: best_val.pt is the best validated epoch, kept across a resume",
          "[experiments][smoke][validation]") {
  const fs::path gradnav = kBuild / "experiments" / "gradnav";
  REQUIRE(fs::exists(gradnav));
  const fs::path dir = fs::temp_directory_path() / ("gradnav_smoke_validation_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  {
    std::ofstream f(dir / "tiny.yaml");
    f << "max_epochs: 2\nhorizon: 8\nsave_interval: 0\ncritic: {iterations: 2}\neval: {num_envs: 2}\n"
         "validation: {interval: 1, num_envs: 2, seed: 5}\n"
         "env: {scene: gate_mid, num_envs: 4, episode_length: 40}\n";
  }
  const char* scenes = std::getenv("GRADNAV_SCENE_DIR");
  const std::string scene_dir = scenes && *scenes ? scenes : (kBuild / "smoke" / "scenes").string();
  const fs::path run = dir / "run";
  auto train = [&](const std::string& args) {
    const std::string cmd = "cd " + kSource.string() + " && GRADNAV_SCENE_DIR=" + scene_dir + " " +
                            gradnav.string() + " train -q " + args + " > " + (dir / "log").string() + " 2>&1";
    const int status = std::system(cmd.c_str());
    INFO(cmd << "\n" << read(dir / "log"));
    REQUIRE(WIFEXITED(status));
    REQUIRE(WEXITSTATUS(status) == 0);
  };
  // Rows of validation.csv: epoch, successes, drones, mean and std return.
  auto rows = [&] {
    std::vector<std::vector<std::string>> r;
    std::ifstream f(run / "validation.csv");
    std::string line;
    std::getline(f, line);
    CHECK(line == "epoch,successes,drones,reward_mean,reward_std");
    while (std::getline(f, line)) r.push_back(csv_cells(line));
    return r;
  };
  // --set merges keys over --config, and the run's config.yaml keeps them (the resume below reads it).
  train("--config " + (dir / "tiny.yaml").string() + " --set '{validation: {num_envs: 3}}' -o " + run.string());
  auto r = rows();
  REQUIRE(r.size() == 2);  // every epoch (interval 1)
  CHECK(r[0][0] == "1");
  CHECK(r[1][2] == "3");  // validation.num_envs drones, from --set
  CHECK(fs::exists(run / "checkpoints" / "best_val.pt"));
  CHECK(fs::exists(run / "policy_best_val.pt"));
  // Each metrics row says where the epoch's time went: the stage seconds are non-negative, rendering and the
  // actor's backward pass took time, and the stages add up to no more than the epoch.
  {
    std::ifstream f(run / "metrics.csv");
    std::string line;
    std::getline(f, line);
    const std::vector<std::string> header = csv_cells(line);
    const auto col = [&](const std::string& name) {
      const auto it = std::find(header.begin(), header.end(), name);
      REQUIRE(it != header.end());
      return std::size_t(it - header.begin());
    };
    const std::vector<std::string> stages = {"render_s", "encoder_s", "dynamics_s", "collision_s", "env_other_s",
                                             "policy_s", "actor_backward_s", "critic_s", "cenet_s"};
    int epochs = 0;
    while (std::getline(f, line)) {
      const std::vector<std::string> c = csv_cells(line);
      REQUIRE(c.size() == header.size());
      double sum = 0.0;
      for (const std::string& name : stages) {
        const double v = std::stod(c[col(name)]);
        CHECK(v >= 0.0);
        sum += v;
      }
      CHECK(std::stod(c[col("render_s")]) > 0.0);
      CHECK(std::stod(c[col("actor_backward_s")]) > 0.0);
      CHECK(sum <= std::stod(c[col("seconds")]) * 1.01 + 1e-3);
      ++epochs;
    }
    CHECK(epochs == 2);
    const std::string table = read(run / "stages.md");
    CHECK(table.find("| rendering |") != std::string::npos);
    CHECK(table.find("| validation |") != std::string::npos);
    CHECK(read(dir / "log").find("time per stage") != std::string::npos);
  }
  // Resumed to 3 epochs: the two rows stay, a third is added.
  train("--config " + (run / "config.yaml").string() + " --resume " + (run / "checkpoints" / "final.pt").string() +
        " --epochs 3 -o " + run.string());
  r = rows();
  REQUIRE(r.size() == 3);
  CHECK(r[2][0] == "3");
  CHECK(r[2][2] == "3");
  // Killed after epoch 3's last.pt but before its validation: a resume there has nothing left to train, runs the
  // missing validation first and reports the validated choice, as the uninterrupted run did.
  {
    const std::string all = read(run / "validation.csv");
    const std::size_t cut = all.rfind('\n', all.size() - 2) + 1;  // without epoch 3's row
    std::ofstream(run / "validation.csv", std::ios::trunc) << all.substr(0, cut);
    fs::remove(run / "summary.yaml");
    train("--config " + (run / "config.yaml").string() + " --resume " + (run / "checkpoints" / "last.pt").string() +
          " --epochs 3 -o " + run.string());
    CHECK(read(run / "validation.csv") == all);
    const std::string summary = read(run / "summary.yaml");
    CHECK(summary.find("best_val_epoch: -1") == std::string::npos);
    CHECK(summary.find("best_val.pt") != std::string::npos);
  }
  // Killed while epoch 3's validation ran beside the training (validations run on a thread of their own): its
  // checkpoints/validating_epoch_3.pt is validated first on resume, once, and then gone; a leftover from beyond the
  // resume epoch is dropped.
  {
    const std::string all = read(run / "validation.csv");
    const std::size_t cut = all.rfind('\n', all.size() - 2) + 1;
    std::ofstream(run / "validation.csv", std::ios::trunc) << all.substr(0, cut);
    fs::copy_file(run / "checkpoints" / "last.pt", run / "checkpoints" / "validating_epoch_3.pt");
    fs::copy_file(run / "checkpoints" / "last.pt", run / "checkpoints" / "validating_epoch_9.pt");
    train("--config " + (run / "config.yaml").string() + " --resume " + (run / "checkpoints" / "last.pt").string() +
          " --epochs 3 -o " + run.string());
    CHECK(read(run / "validation.csv") == all);
    CHECK_FALSE(fs::exists(run / "checkpoints" / "validating_epoch_3.pt"));
    CHECK_FALSE(fs::exists(run / "checkpoints" / "validating_epoch_9.pt"));
  }
  // The validation seed may not be the evaluation's.
  {
    std::ofstream f(dir / "clash.yaml");
    f << "eval: {seed: 5}\nvalidation: {interval: 1, seed: 5}\n";
  }
  const std::string cmd = gradnav.string() + " train -q --config " + (dir / "clash.yaml").string() + " -o " +
                          (dir / "clash").string() + " > " + (dir / "log").string() + " 2>&1";
  const int status = std::system(cmd.c_str());
  CHECK(WEXITSTATUS(status) != 0);
  CHECK(read(dir / "log").find("validation.seed") != std::string::npos);
  // An override that is not a YAML mapping (here key=value) is named in the error.
  const std::string bad = gradnav.string() + " train -q --config " + (dir / "tiny.yaml").string() +
                           " --set 'max_epochs=3' -o " + (dir / "bad").string() + " > " + (dir / "log").string() + " 2>&1";
  CHECK(WEXITSTATUS(std::system(bad.c_str())) != 0);
  CHECK(read(dir / "log").find("override 'max_epochs=3' is not a YAML mapping") != std::string::npos);
  fs::remove_all(dir);
}
