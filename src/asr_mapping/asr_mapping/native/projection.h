// Projection of Gaussian surfels into many cameras without gradients: the same EWA
// splatting as asr_mapping.rasterizer.project (which stays the differentiable path), so
// that a render nobody differentiates (viewpoint scoring, evaluation) runs here whole.
#pragma once

#include <torch/extension.h>

#include <ATen/Parallel.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <vector>

#include "composite.h"

namespace asr {

constexpr int64_t kFeatures = 9;
constexpr double kFrustumMargin = 1.3;  // 3DGS: surfels centred beyond 1.3 x the half view are culled  // colour (3), depth, confidence, normal (3), one (the opacity map)

template <typename T>
struct SurfelArrays {
  const T *means, *rotations, *scales, *colours, *opacities, *confidences;  // rotations: (N, 3, 3)
  int64_t count;
};

template <typename T>
struct View {
  T rotation[9], position[3], fx, fy, cx, cy, limit_x, limit_y;
};

// Splats of one or more cameras, as the compositor takes them.
template <typename T>
struct SplatList {
  std::vector<T> centres, conics, depths, opacities, features;
  std::vector<int64_t> half, camera;
  std::vector<int64_t> order;  // front to back within each camera (the compositor's tiles hold one camera each)
};

// Rotation matrices (N, 3, 3) of quaternions (N, 4) w, x, y, z, normalised first.
template <typename T>
void quaternion_matrices(const T* q, int64_t count, T* out) {
  at::parallel_for(0, count, 1024, [&](int64_t begin, int64_t end) {
    for (int64_t i = begin; i < end; ++i) {
      const T* v = q + 4 * i;
      const T norm = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2] + v[3] * v[3]);
      const T w = v[0] / norm, x = v[1] / norm, y = v[2] / norm, z = v[3] / norm;
      T* r = out + 9 * i;
      r[0] = 1 - 2 * (y * y + z * z), r[1] = 2 * (x * y - w * z), r[2] = 2 * (x * z + w * y);
      r[3] = 2 * (x * y + w * z), r[4] = 1 - 2 * (x * x + z * z), r[5] = 2 * (y * z - w * x);
      r[6] = 2 * (x * z - w * y), r[7] = 2 * (y * z + w * x), r[8] = 1 - 2 * (x * x + y * y);
    }
  });
}

// Appends the splats of surfel i seen by view v (camera index k) when it is visible.
template <typename T>
void project_one(const SurfelArrays<T>& s, int64_t i, const View<T>& v, int64_t k, const Layout& l, T near,
                 T dilation, SplatList<T>& out) {
  const T* m = s.means + 3 * i;
  const T* r = v.rotation;  // optical frame to world: p = R^T (m - position)
  const T d[3] = {m[0] - v.position[0], m[1] - v.position[1], m[2] - v.position[2]};
  T p[3];
  for (int a = 0; a < 3; ++a) p[a] = d[0] * r[0 * 3 + a] + d[1] * r[1 * 3 + a] + d[2] * r[2 * 3 + a];
  if (!(p[2] > near) || !(s.opacities[i] >= T(kAlphaMin))) return;
  const T z = p[2];
  const T ux = p[0] / z, uy = p[1] / z;
  if (!(std::abs(ux) <= v.limit_x) || !(std::abs(uy) <= v.limit_y)) return;
  const T* q = s.rotations + 9 * i;
  T rot[3][3];  // the surfel's axes in the camera frame
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b) rot[a][b] = r[0 * 3 + a] * q[0 * 3 + b] + r[1 * 3 + a] * q[1 * 3 + b] + r[2 * 3 + a] * q[2 * 3 + b];
  const T* sc = s.scales + 2 * i;
  const T jx[3] = {v.fx / z, T(0), -v.fx * ux / z}, jy[3] = {T(0), v.fy / z, -v.fy * uy / z};
  T mx[2], my[2];
  for (int u = 0; u < 2; ++u) {
    mx[u] = jx[0] * rot[0][u] * sc[u] + jx[2] * rot[2][u] * sc[u];
    my[u] = jy[1] * rot[1][u] * sc[u] + jy[2] * rot[2][u] * sc[u];
  }
  const T a = mx[0] * mx[0] + mx[1] * mx[1] + dilation, b = mx[0] * my[0] + mx[1] * my[1];
  const T c = my[0] * my[0] + my[1] * my[1] + dilation;
  const T det = a * c - b * b;
  const T spread = T(0.5) * (a + c) + std::sqrt(std::max(T(0.25) * (a - c) * (a - c) + b * b, T(1e-12)));
  const T radius = T(3) * std::sqrt(spread);
  const T centre_x = v.fx * p[0] / z + v.cx, centre_y = v.fy * p[1] / z + v.cy;
  const bool inside = centre_x + radius > T(-0.5) && centre_x - radius < T(l.width) - T(0.5) &&
                      centre_y + radius > T(-0.5) && centre_y - radius < T(l.height) - T(0.5);
  if (!inside) return;
  const T sigma = radius / T(3);
  const T reach = std::sqrt(std::max(T(2) * std::log(s.opacities[i] / T(kAlphaMin)), T(0)));
  out.half.push_back(std::min<int64_t>(static_cast<int64_t>(std::ceil(sigma * reach)), l.width + l.height));
  out.centres.insert(out.centres.end(), {centre_x, centre_y});
  out.conics.insert(out.conics.end(), {c / det, -b / det, a / det});
  out.depths.push_back(z);
  out.opacities.push_back(s.opacities[i]);
  T normal[3] = {rot[0][2], rot[1][2], rot[2][2]};
  if (normal[0] * p[0] + normal[1] * p[1] + normal[2] * p[2] > T(0))
    for (T& n : normal) n = -n;
  const T* colour = s.colours + 3 * i;
  out.features.insert(out.features.end(),
                      {colour[0], colour[1], colour[2], z, s.confidences[i], normal[0], normal[1], normal[2], T(1)});
  out.camera.push_back(k);
}

// Every camera's splats, camera after camera, each camera's in surfel order.
template <typename T>
SplatList<T> project_views(const SurfelArrays<T>& s, const std::vector<View<T>>& views, const Layout& l, T near,
                           T dilation) {
  std::vector<SplatList<T>> per_view(views.size());
  at::parallel_for(0, static_cast<int64_t>(views.size()), 1, [&](int64_t begin, int64_t end) {
    for (int64_t k = begin; k < end; ++k) {
      SplatList<T>& part = per_view[k];
      for (int64_t i = 0; i < s.count; ++i) project_one(s, i, views[k], k, l, near, dilation, part);
      part.order.resize(part.depths.size());
      std::iota(part.order.begin(), part.order.end(), 0);
      std::stable_sort(part.order.begin(), part.order.end(),
                       [&](int64_t a, int64_t b) { return part.depths[a] < part.depths[b]; });
    }
  });
  SplatList<T> all;
  for (auto& part : per_view) {
    const int64_t first = static_cast<int64_t>(all.depths.size());
    for (int64_t& i : part.order) i += first;
    all.order.insert(all.order.end(), part.order.begin(), part.order.end());
    auto append = [](auto& to, const auto& from) { to.insert(to.end(), from.begin(), from.end()); };
    append(all.centres, part.centres), append(all.conics, part.conics), append(all.depths, part.depths);
    append(all.opacities, part.opacities), append(all.features, part.features), append(all.half, part.half);
    append(all.camera, part.camera);
  }
  return all;
}

}  // namespace asr
