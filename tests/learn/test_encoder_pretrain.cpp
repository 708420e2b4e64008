// learn/encoder_pretrain.h: a backbone trained on rendered images to predict the pooled depth d_t beats the
// default frozen random backbone with a fitted linear head, and its weights load as visual.weights.
#include "tests/sim/torch_catch.h"

#include <cstdlib>
#include <filesystem>

#include <torch/torch.h>

#include "core/error.h"
#include "learn/encoder_pretrain.h"
#include "learn/networks.h"
#include "tests/temp_dir.h"

using namespace gradnav;
using namespace gradnav::learn;

namespace {

using gradnav::test::TempDir;

// A tiny budget: 600 + 200 images of long_traj_mid, 10 epochs of 19 batches (~10 s on one core).
EncoderPretrainConfig tiny_config(const std::string& dir) {
  EncoderPretrainConfig c;
  c.scene = "long_traj_mid";
  // The named scene is synthesized on first use; into the test's folder unless a scene cache is set.
  if (!std::getenv("GRADNAV_SCENE_DIR")) c.scene_cache_dir = dir + "/scenes";
  c.train_images = 600;
  c.heldout_images = 200;
  c.epochs = 10;
  c.batch_size = 32;
  c.render_batch = 200;
  c.seed = 3;
  return c;
}

}  // namespace

TEST_CASE("encoder pretraining: the held-out depth loss falls below the frozen random probe's", "[learn][pretrain]") {
  const TempDir tmp("test_pretrain_tiny");
  const EncoderPretrainConfig cfg = tiny_config(tmp.dir.string());
  VisualEncoder enc{nullptr};
  int render_calls = 0, train_calls = 0;
  const EncoderPretrainResult r = pretrain_encoder(cfg, enc, [&](const EncoderPretrainProgress& p) {
    render_calls += p.phase == EncoderPretrainProgress::Phase::kRender;
    train_calls += p.phase == EncoderPretrainProgress::Phase::kTrain;
  });
  INFO("mean " << r.mean_heldout_mse << ", probe " << r.probe_heldout_mse << ", trained " << r.trained_heldout_mse);
  // Depth targets are metres in [0, 10]: a room-sized mean and spread.
  CHECK(r.mean_depth > 1.0);
  CHECK(r.mean_depth < 10.0);
  // The probe finds depth in the random features (beats the mean), the trained backbone finds more.
  CHECK(r.probe_heldout_mse < r.mean_heldout_mse);
  CHECK(r.trained_heldout_mse < r.probe_heldout_mse);
  REQUIRE(r.epochs.size() == 10);
  CHECK(r.epochs.back().heldout_mse < r.epochs.front().heldout_mse);
  CHECK(render_calls == 4);        // 800 images in batches of 200
  CHECK(train_calls == 10 * 19);   // one per minibatch
  for (auto& p : enc->parameters()) CHECK_FALSE(p.requires_grad());  // frozen again, ready for the policy

  // The saved weights (backbone + depth head) are what visual.weights loads: the same embedding.
  enc->save_backbone(tmp.path("encoder.pt"));
  VisualEncoder loaded("small_cnn", 24);
  loaded->load_backbone(tmp.path("encoder.pt"));
  const torch::Tensor rgb = torch::rand({4, 36, 64, 3});
  CHECK(torch::equal(loaded->forward(rgb), enc->forward(rgb)));
}

TEST_CASE("encoder pretraining: bad settings are refused", "[learn][pretrain]") {
  const TempDir tmp("test_pretrain_bad");
  VisualEncoder enc{nullptr};
  EncoderPretrainConfig c = tiny_config(tmp.dir.string());
  c.epochs = 0;
  CHECK_THROWS_WITH(pretrain_encoder(c, enc), Catch::Contains("epochs must be positive"));
  c = tiny_config(tmp.dir.string());
  c.backbone = "none";
  CHECK_THROWS_WITH(pretrain_encoder(c, enc), Catch::Contains("nothing to train"));
  c = tiny_config(tmp.dir.string());
  c.scene = "no_such_scene";
  CHECK_THROWS_AS(pretrain_encoder(c, enc), Error);
}
