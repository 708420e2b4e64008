#include "planning/figure.h"

#include <algorithm>
#include <cmath>
#include <vector>
#include <cstdio>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/error.h"

namespace gradnav::planning {

namespace {

struct View {
  int ax_h, ax_v;          // world axes shown horizontally / vertically
  cv::Rect rect;           // panel area in the image
  double x0, v0, scale;    // world min of each axis, pixels per metre
  cv::Point to_px(const Eigen::Vector3d& p) const {
    return {rect.x + int((p[ax_h] - x0) * scale + 0.5), rect.y + rect.height - int((p[ax_v] - v0) * scale + 0.5)};
  }
};

cv::Scalar speed_color(double v, double v_max) {
  static cv::Mat lut = [] {
    cv::Mat ramp(1, 256, CV_8UC1);
    for (int i = 0; i < 256; ++i) ramp.at<uchar>(0, i) = uchar(i);
    cv::Mat colored;
    cv::applyColorMap(ramp, colored, cv::COLORMAP_TURBO);
    return colored;
  }();
  const int i = std::clamp(int(255.0 * v / std::max(v_max, 1e-9)), 0, 255);
  const cv::Vec3b c = lut.at<cv::Vec3b>(0, i);
  return cv::Scalar(c[0], c[1], c[2]);
}

}  // namespace

void write_plan_figure(const std::string& png_path, const PlanningScene& scene, const PlanResult& plan, double v_max) {
  const Eigen::AlignedBox3d& b = scene.spec.bounds_W;
  const int panel_w = 1100;
  const double scale = panel_w / b.sizes().x();
  const int top_h = int(b.sizes().y() * scale), side_h = int(b.sizes().z() * scale);
  const int margin = 40, bar_w = 90;
  const int W = margin + panel_w + bar_w, H = margin + top_h + margin + side_h + margin;
  cv::Mat img(H, W, CV_8UC3, cv::Scalar(255, 255, 255));
  View top{0, 1, cv::Rect(margin / 2, margin, panel_w, top_h), b.min().x(), b.min().y(), scale};
  View side{0, 2, cv::Rect(margin / 2, margin + top_h + margin, panel_w, side_h), b.min().x(), b.min().z(), scale};

  // Obstacle points are sliced along the flight: per 0.1 m of x, the top view shows points within 0.3 m of the
  // trajectory's height there and the side view points within 0.4 m of its lateral position.
  constexpr double kBin = 0.1, kDz = 0.3, kDy = 0.4;
  const int nbins = std::max(1, int(std::ceil(b.sizes().x() / kBin)) + 1);
  std::vector<double> zlo(nbins, 1e9), zhi(nbins, -1e9), ylo(nbins, 1e9), yhi(nbins, -1e9);
  auto bin_of = [&](double x) { return std::clamp(int((x - b.min().x()) / kBin), 0, nbins - 1); };
  for (const auto& smp : plan.trajectory.samples) {
    const int i = bin_of(smp.p_W.x());
    zlo[i] = std::min(zlo[i], smp.p_W.z());
    zhi[i] = std::max(zhi[i], smp.p_W.z());
    ylo[i] = std::min(ylo[i], smp.p_W.y());
    yhi[i] = std::max(yhi[i], smp.p_W.y());
  }
  for (int pass = 0; pass < 2; ++pass)  // fill empty bins from their neighbours (forward, then backward)
    for (int k = 1; k < nbins; ++k) {
      const int i = pass == 0 ? k : nbins - 1 - k, j = pass == 0 ? i - 1 : i + 1;
      if (zlo[i] > zhi[i] && zlo[j] <= zhi[j]) {
        zlo[i] = zlo[j];
        zhi[i] = zhi[j];
        ylo[i] = ylo[j];
        yhi[i] = yhi[j];
      }
    }
  const std::vector<Eigen::Vector3f> pts = obstacle_points(scene.obstacles, 0.1);
  for (const View* v : {&top, &side}) {
    cv::rectangle(img, v->rect, cv::Scalar(120, 120, 120), 1);
    for (const Eigen::Vector3f& pf : pts) {
      const Eigen::Vector3d p = pf.cast<double>();
      const int i = bin_of(p.x());
      if (v == &top && (p.z() < zlo[i] - kDz || p.z() > zhi[i] + kDz)) continue;
      if (v == &side && (p.y() < ylo[i] - kDy || p.y() > yhi[i] + kDy)) continue;
      const cv::Point q = v->to_px(p);
      if (v->rect.contains(q)) cv::rectangle(img, cv::Rect(q.x, q.y, 2, 2), cv::Scalar(165, 165, 165), cv::FILLED);
    }
    // OMPL path.
    for (std::size_t i = 1; i < plan.path.path_W.size(); ++i)
      cv::line(img, v->to_px(plan.path.path_W[i - 1]), v->to_px(plan.path.path_W[i]), cv::Scalar(40, 40, 40), 1,
               cv::LINE_AA);
    // Trajectory coloured by speed.
    const auto& S = plan.trajectory.samples;
    for (std::size_t i = 1; i < S.size(); ++i)
      cv::line(img, v->to_px(S[i - 1].p_W), v->to_px(S[i].p_W), speed_color(S[i].v_W.norm(), v_max), 3, cv::LINE_AA);
    // Route points.
    for (std::size_t m = 0; m < plan.route_W.size(); ++m) {
      cv::Scalar c(40, 40, 220);                                   // waypoint: red
      if (m == 0) c = cv::Scalar(40, 170, 40);                     // start: green
      else if (m + 1 == plan.route_W.size()) c = cv::Scalar(200, 80, 20);  // goal: blue
      else if (scene.spec.gate && (plan.route_W[m] - scene.spec.gate->center_W).norm() < 1e-9)
        c = cv::Scalar(0, 140, 255);                               // gate centre: orange
      cv::circle(img, v->to_px(plan.route_W[m]), 6, c, 2, cv::LINE_AA);
    }
  }
  char title[256];
  std::snprintf(title, sizeof title, "%s: top view (x-y; obstacles within %.1f m of the flight height)   path %.1f m, trajectory %.1f s",
                scene.spec.name.c_str(), kDz, polyline_length(plan.path.path_W), plan.trajectory.duration());
  cv::putText(img, title, {top.rect.x, top.rect.y - 12}, cv::FONT_HERSHEY_SIMPLEX, 0.55, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  std::snprintf(title, sizeof title, "side view (x-z; obstacles within %.1f m of the flight's y)   grey: obstacles, black: OMPL path, colour: speed",
                kDy);
  cv::putText(img, title, {side.rect.x, side.rect.y - 12}, cv::FONT_HERSHEY_SIMPLEX, 0.55, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  // Colour bar.
  const int bx = margin / 2 + panel_w + 25, by = margin, bh = top_h + margin + side_h;
  for (int y = 0; y < bh; ++y)
    cv::line(img, {bx, by + y}, {bx + 18, by + y}, speed_color(v_max * (1.0 - double(y) / bh), v_max), 1);
  cv::rectangle(img, cv::Rect(bx, by, 18, bh), cv::Scalar(0, 0, 0), 1);
  for (int k = 0; k <= 4; ++k) {
    char lab[32];
    std::snprintf(lab, sizeof lab, "%.1f", v_max * k / 4.0);
    cv::putText(img, lab, {bx + 22, by + bh - int(bh * k / 4.0) + 4}, cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 0), 1,
                cv::LINE_AA);
  }
  cv::putText(img, "m/s", {bx - 2, by - 12}, cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  if (!cv::imwrite(png_path, img, {cv::IMWRITE_PNG_COMPRESSION, 9}))
    throw Error(png_path + ": cannot write the figure");
}

}  // namespace gradnav::planning
