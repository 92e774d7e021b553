#include "enclose/render/ground_truth.hpp"
#include "enclose/perception/angles.hpp"

#include <algorithm>
#include <cmath>
#include <set>

#include "enclose/render/geometry.hpp"

namespace enclose::render {

namespace {

/// Does the segment o + t d, t in (0, 1), pass through the solid cylinder?
bool segment_hits_cylinder(const Eigen::Vector3d& o, const Eigen::Vector3d& d, const Cylinder& c) {
  const Eigen::Vector2d oc = o.head<2>() - c.center_W;
  const Eigen::Vector2d dd = d.head<2>();
  const double a = dd.squaredNorm(), b = oc.dot(dd), cc = oc.squaredNorm() - c.radius * c.radius;
  // Interval of t inside the infinite cylinder.
  double t0, t1;
  if (a < 1e-18) {
    if (cc > 0) return false;
    t0 = -1e300, t1 = 1e300;
  } else {
    const double disc = b * b - a * cc;
    if (disc <= 0) return false;
    const double sq = std::sqrt(disc);
    t0 = (-b - sq) / a, t1 = (-b + sq) / a;
  }
  // Intersect with the slab 0 <= z <= height.
  if (std::abs(d.z()) < 1e-18) {
    if (o.z() < 0 || o.z() > c.height) return false;
  } else {
    double z0 = (0 - o.z()) / d.z(), z1 = (c.height - o.z()) / d.z();
    if (z0 > z1) std::swap(z0, z1);
    t0 = std::max(t0, z0), t1 = std::min(t1, z1);
  }
  const double lo = std::max(t0, 1e-9), hi = std::min(t1, 1 - 1e-9);
  return lo < hi;
}

bool segment_hits_box(const Eigen::Vector3d& o, const Eigen::Vector3d& d, const Box& b) {
  const Eigen::Matrix3d R = Eigen::AngleAxisd(b.yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const Eigen::Vector3d lo_ = R.transpose() * (o - b.center_W), dl = R.transpose() * d;
  double t0 = 1e-9, t1 = 1 - 1e-9;
  for (int k = 0; k < 3; ++k) {
    const double h = 0.5 * b.size[k];
    if (std::abs(dl[k]) < 1e-18) {
      if (std::abs(lo_[k]) > h) return false;
      continue;
    }
    double a = (-h - lo_[k]) / dl[k], c = (h - lo_[k]) / dl[k];
    if (a > c) std::swap(a, c);
    t0 = std::max(t0, a), t1 = std::min(t1, c);
    if (t0 >= t1) return false;
  }
  return true;
}

bool in_image(const perception::CameraModel& m, const Eigen::Vector3d& p_C, Eigen::Vector2d* px_out = nullptr) {
  if (p_C.z() <= 1e-6) return false;
  const Eigen::Vector2d px = m.project(p_C);
  if (px_out) *px_out = px;
  return px.x() >= -0.5 && px.x() <= m.intrinsics.width - 0.5 && px.y() >= -0.5 && px.y() <= m.intrinsics.height - 0.5;
}

}  // namespace

bool occluded(const Scene& scene, const Eigen::Vector3d& p_W, int skip, int* blocker) {
  const Eigen::Vector3d o = scene.camera.T_WC.translation();
  const Eigen::Vector3d d = p_W - o;
  for (std::size_t j = 0; j < scene.cylinders.size(); ++j) {
    if (static_cast<int>(j) == skip) continue;
    if (segment_hits_cylinder(o, d, scene.cylinders[j])) {
      if (blocker) *blocker = scene.cylinders[j].object_id;
      return true;
    }
  }
  for (const Box& b : scene.boxes)
    if (segment_hits_box(o, d, b)) {
      if (blocker) *blocker = -2;
      return true;
    }
  return false;
}

GroundTruth compute_ground_truth(const Scene& scene) {
  GroundTruth g;
  const Eigen::Isometry3d T_CW = scene.camera.T_WC.inverse();
  const Eigen::Vector3d eye = scene.camera.T_WC.translation();
  const Eigen::Vector3d axis = scene.camera.T_WC.linear().col(2);
  g.camera_yaw = std::atan2(axis.y(), axis.x());
  g.camera_tilt = std::asin(std::clamp(-axis.z(), -1.0, 1.0));
  const perception::CameraModel& model = scene.camera.model;

  // Tags on every cylinder.
  for (std::size_t ci = 0; ci < scene.cylinders.size(); ++ci) {
    const Cylinder& c = scene.cylinders[ci];
    const int n = static_cast<int>(c.tags.ids.size());
    for (int k = 0; k < n; ++k) {
      const double theta = c.tags.phase + 2 * M_PI * k / n;
      const Eigen::Vector3d normal(std::cos(theta), std::sin(theta), 0);
      const Eigen::Vector3d centre(c.center_W.x() + c.radius * normal.x(), c.center_W.y() + c.radius * normal.y(),
                                   c.tags.center_height);
      TagTruth t;
      t.id = c.tags.ids[static_cast<std::size_t>(k)];
      t.object_id = c.object_id;
      t.view_angle = std::acos(std::clamp(normal.dot((eye - centre).normalized()), -1.0, 1.0));
      if (t.view_angle > kTagMaxViewAngle) continue;
      // Increasing azimuth is the viewer's right when facing the tag from outside.
      const double half_angle = 0.5 * c.tags.size / c.radius, half_z = 0.5 * c.tags.size;
      const double da[4] = {-half_angle, half_angle, half_angle, -half_angle};
      const double dz[4] = {half_z, half_z, -half_z, -half_z};
      bool ok = in_image(model, T_CW * centre, &t.center_px) && !occluded(scene, centre, static_cast<int>(ci));
      for (int q = 0; q < 4 && ok; ++q) {
        const double a = theta + da[q];
        const Eigen::Vector3d p(c.center_W.x() + c.radius * std::cos(a), c.center_W.y() + c.radius * std::sin(a),
                                c.tags.center_height + dz[q]);
        ok = in_image(model, T_CW * p, &t.corners_px[static_cast<std::size_t>(q)]) &&
             !occluded(scene, p, static_cast<int>(ci));
      }
      // A turned pattern's own top-left corner (what a decoder reports first) is another
      // of the square's four points: label the corners in the pattern's order.
      const int turns = c.tags.turns_of(static_cast<std::size_t>(k));
      if (turns != 0) {
        const auto upright = t.corners_px;
        for (int q = 0; q < 4; ++q)
          t.corners_px[static_cast<std::size_t>(q)] = upright[static_cast<std::size_t>((q - turns + 4) % 4)];
      }
      if (ok) g.tags.push_back(t);
    }
  }

  const int ti = scene.target_index();
  if (ti < 0) return g;
  const Cylinder& target = scene.cylinders[static_cast<std::size_t>(ti)];
  g.target_present = true;
  const Tangents tan = tangent_points(target.center_W, target.radius, eye.head<2>());
  g.phi_W = tan.phi;
  g.phi_C = perception::wrap_pi(tan.phi - g.camera_yaw);
  g.beta = tan.beta;
  g.rho = tan.distance;
  const Eigen::Vector3d mid(0.5 * (tan.left.x() + tan.right.x()), 0.5 * (tan.left.y() + tan.right.y()), eye.z());
  std::set<int> blockers;
  // A point of the target counts when it is in the image and nothing hides it; the
  // robots that hide any sampled point are collected.
  auto sample_visible = [&](const Eigen::Vector3d& p) {
    if (!in_image(model, T_CW * p)) return false;
    int who = -3;
    if (!occluded(scene, p, ti, &who)) return true;
    if (who >= 0) blockers.insert(who);
    return false;
  };
  auto fill_edge = [&](EdgeTruth& e, const Eigen::Vector2d& xy, double azimuth) {
    e.bottom_W = Eigen::Vector3d(xy.x(), xy.y(), 0.0);
    e.top_W = Eigen::Vector3d(xy.x(), xy.y(), target.height);
    e.azimuth_W = azimuth;
    e.line_px = vertical_line_in_image(model.intrinsics, T_CW, xy, mid);
    constexpr int kSamples = 64;
    int visible = 0;
    for (int i = 0; i < kSamples; ++i)
      visible += sample_visible(Eigen::Vector3d(xy.x(), xy.y(), target.height * (i + 0.5) / kSamples));
    e.visible_fraction = static_cast<double>(visible) / kSamples;
  };
  fill_edge(g.left, tan.left, tan.phi + tan.beta);
  fill_edge(g.right, tan.right, tan.phi - tan.beta);

  // The visible side surface: azimuths between the tangent points on the camera's side.
  constexpr int kAround = 32, kUp = 24;
  const Eigen::Vector2d to_eye = (eye.head<2>() - target.center_W).normalized();
  const double centre_az = std::atan2(to_eye.y(), to_eye.x());
  const double half_arc = M_PI / 2 - tan.beta;
  int visible = 0, total = 0;
  for (int i = 0; i < kAround; ++i)
    for (int j = 0; j < kUp; ++j) {
      const double a = centre_az + half_arc * (2.0 * (i + 0.5) / kAround - 1.0);
      ++total;
      visible += sample_visible(Eigen::Vector3d(target.center_W.x() + target.radius * std::cos(a),
                                                target.center_W.y() + target.radius * std::sin(a),
                                                target.height * (j + 0.5) / kUp));
    }
  g.visible_fraction = static_cast<double>(visible) / total;
  g.occluding_robots.assign(blockers.begin(), blockers.end());
  return g;
}

}  // namespace enclose::render
