// Pins the pixel convention of the pinhole camera (core/conventions.h, camera frame C).
#include <catch2/catch.hpp>

#include "render/camera.h"

using namespace gradnav;

TEST_CASE("pixel centres sit at (u + 0.5, v + 0.5): the principal point of an even image is a pixel corner",
          "[conventions]") {
  const PinholeCamera cam = PinholeCamera::from_fov(64, 36, 69.3, 42.5);
  CHECK(cam.cx == Approx(32.0));
  CHECK(cam.cy == Approx(18.0));
  CHECK(cam.hfov_deg() == Approx(69.3));
  const PinholeCamera paper = PinholeCamera::paper_drone(256, 144);
  CHECK(paper.fx == Approx(185.18).margin(0.01));
  CHECK(paper.hfov_deg() == Approx(69.3).margin(0.1));
  CHECK(paper.vfov_deg() == Approx(42.5).margin(0.1));
}
