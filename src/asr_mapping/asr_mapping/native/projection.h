// Projection of Gaussian surfels into many cameras without gradients: the same EWA
// splatting as asr_mapping.rasterizer.project (which stays the differentiable path), so
// that a render nobody differentiates (viewpoint scoring, evaluation) runs here whole.
#pragma once

#include <torch/extension.h>

#include <ATen/Parallel.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <numeric>
#include <type_traits>
#include <vector>

#include "composite.h"

namespace asr {

constexpr int64_t kFeatures = 9;  // colour (3), depth, confidence, normal (3), one (the opacity map)
constexpr double kFrustumMargin = 1.3;  // 3DGS: surfels centred beyond 1.3 x the half view are culled

template <typename T>
struct SurfelArrays {
  const T *means, *rotations, *scales, *colours, *opacities, *confidences;  // rotations: (N, 3, 3)
  const T* reach;  // per surfel, reach_of(opacity), for a render of many cameras; null: computed per splat
  int64_t count;
};

// How many standard deviations from its centre a splat of this opacity keeps alpha at kAlphaMin or above.
template <typename T>
T reach_of(T opacity) {
  return std::sqrt(std::max(T(2) * std::log(opacity / T(kAlphaMin)), T(0)));
}

template <typename T>
struct View {
  T rotation[9], position[3], fx, fy, cx, cy, limit_x, limit_y;
};

// Splats of one or more cameras, as the compositor takes them.
template <typename T>
struct SplatList {
  std::vector<T> centres, conics, depths, opacities, features;
  std::vector<int64_t> half, camera, ids;  // ids: the surfel each splat comes from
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

// A surfel's centre (p) and axes (rot) in the camera frame: p = R^T (m - position), rot = R^T Rq.
template <typename T>
void camera_point(const SurfelArrays<T>& s, int64_t i, const View<T>& v, T p[3]) {
  const T* m = s.means + 3 * i;
  const T* r = v.rotation;  // optical frame to world
  const T d[3] = {m[0] - v.position[0], m[1] - v.position[1], m[2] - v.position[2]};
  for (int a = 0; a < 3; ++a) p[a] = d[0] * r[0 * 3 + a] + d[1] * r[1 * 3 + a] + d[2] * r[2 * 3 + a];
}

template <typename T>
void camera_axes(const SurfelArrays<T>& s, int64_t i, const View<T>& v, T rot[3][3]) {
  const T* r = v.rotation;
  const T* q = s.rotations + 9 * i;
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b)
      rot[a][b] = r[0 * 3 + a] * q[0 * 3 + b] + r[1 * 3 + a] * q[1 * 3 + b] + r[2 * 3 + a] * q[2 * 3 + b];
}

// Whether a surfel centred at p (camera frame) with this opacity can be seen: in front of the near plane,
// opaque enough, inside the widened frustum. Without branches, so that a loop over every surfel stays tight.
template <typename T>
bool in_frustum(const T p[3], T opacity, const View<T>& v, T near) {
  return (p[2] > near) & (opacity >= T(kAlphaMin)) & (std::abs(p[0] / p[2]) <= v.limit_x) &
         (std::abs(p[1] / p[2]) <= v.limit_y);
}

// Appends the splats of surfel i seen by view v (camera index k) when it is visible.
template <typename T>
void project_one(const SurfelArrays<T>& s, int64_t i, const View<T>& v, int64_t k, const Layout& l, T near,
                 T dilation, SplatList<T>& out) {
  T p[3];
  camera_point(s, i, v, p);
  if (!in_frustum(p, s.opacities[i], v, near)) return;
  const T z = p[2];
  const T ux = p[0] / z, uy = p[1] / z;
  T rot[3][3];
  camera_axes(s, i, v, rot);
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
  const T reach = s.reach ? s.reach[i] : reach_of(s.opacities[i]);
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
  out.ids.push_back(i);
}

// Per surfel, in_frustum, in a tight pass before project_one runs for the few surfels a camera can see.
template <typename T>
void frustum_mask(const SurfelArrays<T>& s, const View<T>& v, T near, std::vector<unsigned char>& mask) {
  mask.resize(s.count);
  for (int64_t i = 0; i < s.count; ++i) {
    T p[3];
    camera_point(s, i, v, p);
    mask[i] = in_frustum(p, s.opacities[i], v, near);
  }
}

// The order of ``depths`` from near to far, equal depths in index order: std::stable_sort's, by a
// least-significant-digit radix sort on the bits of a positive float (their order as integers is the
// floats'), which takes a few passes over the splats instead of a merge sort's log n.
template <typename T>
std::vector<int64_t> depth_order(const std::vector<T>& depths) {
  const int64_t n = static_cast<int64_t>(depths.size());
  std::vector<int64_t> order(n);
  std::iota(order.begin(), order.end(), 0);
  const bool positive = std::all_of(depths.begin(), depths.end(), [](T d) { return d > T(0); });
  if (!std::is_same_v<T, float> || n < 256 || !positive) {
    std::stable_sort(order.begin(), order.end(), [&](int64_t a, int64_t b) { return depths[a] < depths[b]; });
    return order;
  }
  std::vector<uint32_t> keys(n);
  std::memcpy(keys.data(), depths.data(), n * sizeof(float));
  std::vector<int64_t> sorted(n);
  constexpr int kBits = 11, kBins = 1 << kBits;
  for (int shift = 0; shift < 32; shift += kBits) {
    std::vector<int64_t> start(kBins + 1, 0);
    for (const int64_t i : order) ++start[((keys[i] >> shift) & (kBins - 1)) + 1];
    for (int b = 0; b < kBins; ++b) start[b + 1] += start[b];
    for (const int64_t i : order) sorted[start[(keys[i] >> shift) & (kBins - 1)]++] = i;
    order.swap(sorted);
  }
  return order;
}

// One camera's splats (camera index k), in surfel order, and their front-to-back order.
template <typename T>
SplatList<T> project_camera(const SurfelArrays<T>& s, const View<T>& v, int64_t k, const Layout& l, T near,
                            T dilation) {
  SplatList<T> part;
  std::vector<unsigned char> mask;
  frustum_mask(s, v, near, mask);
  for (int64_t i = 0; i < s.count; ++i)
    if (mask[i]) project_one(s, i, v, k, l, near, dilation, part);
  part.order = depth_order(part.depths);
  return part;
}

// Every camera's splats, camera after camera, each camera's in surfel order.
template <typename T>
SplatList<T> project_views(const SurfelArrays<T>& s, const std::vector<View<T>>& views, const Layout& l, T near,
                           T dilation) {
  std::vector<SplatList<T>> per_view(views.size());
  at::parallel_for(0, static_cast<int64_t>(views.size()), 1, [&](int64_t begin, int64_t end) {
    for (int64_t k = begin; k < end; ++k) per_view[k] = project_camera(s, views[k], k, l, near, dilation);
  });
  SplatList<T> all;
  for (auto& part : per_view) {
    const int64_t first = static_cast<int64_t>(all.depths.size());
    for (int64_t& i : part.order) i += first;
    all.order.insert(all.order.end(), part.order.begin(), part.order.end());
    auto append = [](auto& to, const auto& from) { to.insert(to.end(), from.begin(), from.end()); };
    append(all.centres, part.centres), append(all.conics, part.conics), append(all.depths, part.depths);
    append(all.opacities, part.opacities), append(all.features, part.features), append(all.half, part.half);
    append(all.camera, part.camera), append(all.ids, part.ids);
  }
  return all;
}

// The whole render of many cameras, one camera per task: each projects, sorts, bins and
// composites its own splats, so that nothing is gathered across cameras. The same splats,
// lists and sums as project_views then bin and composite over all cameras; out (C*H*W, F).
template <typename T>
void render_views(const SurfelArrays<T>& s, const std::vector<View<T>>& views, int64_t width, int64_t height,
                  T near, T dilation, T* out) {
  const Layout one = layout_of(1, width, height);
  const int64_t pixels = width * height;
  at::parallel_for(0, static_cast<int64_t>(views.size()), 1, [&](int64_t begin, int64_t end) {
    TileScratch scratch(kFeatures);
    std::vector<double> transmittance(pixels);
    std::vector<int64_t> last(pixels), list;
    for (int64_t k = begin; k < end; ++k) {
      const SplatList<T> part = project_camera(s, views[k], 0, one, near, dilation);
      std::vector<int64_t> off(one.tiles() + 1, 0);
      bin_into(part.centres.data(), part.half.data(), static_cast<const int64_t*>(nullptr), part.order.data(),
               static_cast<int64_t>(part.order.size()), one, off.data(), [&](int64_t length) {
                 list.resize(length);
                 return list.data();
               });
      const Splats<T> splats{part.centres.data(), part.conics.data(), part.opacities.data(), part.features.data(),
                             part.half.data(), kFeatures};
      for (int64_t tile = 0; tile < one.tiles(); ++tile)
        composite_tile(splats, one, tile, off.data(), list.data(), out + k * pixels * kFeatures,
                       transmittance.data(), last.data(), scratch);
    }
  });
}

// Gradients of one camera's splats (centre 2, conic 3, opacity 1, features 9 per row)
// back to the surfels they come from: means 3, quaternions 4, scales 2, colours 3,
// opacities 1, confidences 1 per surfel row (rows of surfels no splat came from stay 0).
template <typename T>
struct SurfelGrads {
  T *means, *quaternions, *scales, *colours, *opacities, *confidences;
};

template <typename T>
void project_backward(const SurfelArrays<T>& s, const T* quaternions, const View<T>& v, const int64_t* ids,
                      int64_t count, const T* g_centres, const T* g_conics, const T* g_opacities,
                      const T* g_features, T dilation, SurfelGrads<T> out) {
  at::parallel_for(0, count, 256, [&](int64_t begin, int64_t end) {
    for (int64_t n = begin; n < end; ++n) {
      const int64_t i = ids[n];
      const T* r = v.rotation;
      T p[3], rot[3][3];
      camera_point(s, i, v, p);
      camera_axes(s, i, v, rot);
      const T* sc = s.scales + 2 * i;
      const T z = p[2], ux = p[0] / z, uy = p[1] / z;
      const T jac[2][3] = {{v.fx / z, T(0), -v.fx * ux / z}, {T(0), v.fy / z, -v.fy * uy / z}};
      T tangent[3][2], mm[2][2];
      for (int k = 0; k < 3; ++k)
        for (int u = 0; u < 2; ++u) tangent[k][u] = rot[k][u] * sc[u];
      for (int a = 0; a < 2; ++a)
        for (int u = 0; u < 2; ++u)
          mm[a][u] = jac[a][0] * tangent[0][u] + jac[a][1] * tangent[1][u] + jac[a][2] * tangent[2][u];
      const T ca = mm[0][0] * mm[0][0] + mm[0][1] * mm[0][1] + dilation;
      const T cb = mm[0][0] * mm[1][0] + mm[0][1] * mm[1][1];
      const T cc = mm[1][0] * mm[1][0] + mm[1][1] * mm[1][1] + dilation;
      const T det = ca * cc - cb * cb, det2 = det * det;
      // conic = (c, -b, a) / det
      const T* gq = g_conics + 3 * n;
      const T g_a = (-gq[0] * cc * cc + gq[1] * cb * cc - gq[2] * cb * cb) / det2;
      const T g_b = (T(2) * gq[0] * cb * cc - gq[1] * (det + T(2) * cb * cb) + T(2) * gq[2] * ca * cb) / det2;
      const T g_c = (-gq[0] * cb * cb + gq[1] * ca * cb - gq[2] * ca * ca) / det2;
      T g_m[2][2];
      for (int u = 0; u < 2; ++u) {
        g_m[0][u] = T(2) * g_a * mm[0][u] + g_b * mm[1][u];
        g_m[1][u] = g_b * mm[0][u] + T(2) * g_c * mm[1][u];
      }
      T g_jac[2][3] = {}, g_rot[3][3] = {};
      for (int a = 0; a < 2; ++a)
        for (int k = 0; k < 3; ++k)
          for (int u = 0; u < 2; ++u) g_jac[a][k] += g_m[a][u] * tangent[k][u];
      T* gs = out.scales + 2 * i;
      for (int k = 0; k < 3; ++k)
        for (int u = 0; u < 2; ++u) {
          const T g_t = g_m[0][u] * jac[0][k] + g_m[1][u] * jac[1][k];
          g_rot[k][u] += g_t * sc[u];
          gs[u] += g_t * rot[k][u];
        }
      const T* gf = g_features + kFeatures * n;
      const bool flipped = rot[0][2] * p[0] + rot[1][2] * p[1] + rot[2][2] * p[2] > T(0);
      for (int k = 0; k < 3; ++k) g_rot[k][2] += flipped ? -gf[5 + k] : gf[5 + k];
      // p's gradient: through the Jacobian, the centre and the depth feature.
      const T* gcen = g_centres + 2 * n;
      const T z2 = z * z, z3 = z2 * z;
      T g_p[3] = {g_jac[0][2] * (-v.fx / z2) + gcen[0] * v.fx / z, g_jac[1][2] * (-v.fy / z2) + gcen[1] * v.fy / z,
                  g_jac[0][0] * (-v.fx / z2) + g_jac[1][1] * (-v.fy / z2) + g_jac[0][2] * (T(2) * v.fx * p[0] / z3) +
                      g_jac[1][2] * (T(2) * v.fy * p[1] / z3) - gcen[0] * v.fx * p[0] / z2 -
                      gcen[1] * v.fy * p[1] / z2 + gf[3]};
      T* gm = out.means + 3 * i;
      for (int j = 0; j < 3; ++j) gm[j] += r[j * 3 + 0] * g_p[0] + r[j * 3 + 1] * g_p[1] + r[j * 3 + 2] * g_p[2];
      // rot = R^T Rq, then Rq of the normalised quaternion, then the normalisation.
      T g_rq[3][3];
      for (int j = 0; j < 3; ++j)
        for (int b = 0; b < 3; ++b)
          g_rq[j][b] = r[j * 3 + 0] * g_rot[0][b] + r[j * 3 + 1] * g_rot[1][b] + r[j * 3 + 2] * g_rot[2][b];
      const T* qv = quaternions + 4 * i;
      const T norm = std::sqrt(qv[0] * qv[0] + qv[1] * qv[1] + qv[2] * qv[2] + qv[3] * qv[3]);
      const T w = qv[0] / norm, x = qv[1] / norm, y = qv[2] / norm, zq = qv[3] / norm;
      const T(&g)[3][3] = g_rq;
      const T g_qn[4] = {
          T(2) * (-zq * g[0][1] + y * g[0][2] + zq * g[1][0] - x * g[1][2] - y * g[2][0] + x * g[2][1]),
          T(2) * (y * g[0][1] + zq * g[0][2] + y * g[1][0] - T(2) * x * g[1][1] - w * g[1][2] + zq * g[2][0] +
                  w * g[2][1] - T(2) * x * g[2][2]),
          T(2) * (-T(2) * y * g[0][0] + x * g[0][1] + w * g[0][2] + x * g[1][0] + zq * g[1][2] - w * g[2][0] +
                  zq * g[2][1] - T(2) * y * g[2][2]),
          T(2) * (-T(2) * zq * g[0][0] - w * g[0][1] + x * g[0][2] + w * g[1][0] - T(2) * zq * g[1][1] +
                  y * g[1][2] + x * g[2][0] + y * g[2][1])};
      const T dot = w * g_qn[0] + x * g_qn[1] + y * g_qn[2] + zq * g_qn[3];
      const T qn[4] = {w, x, y, zq};
      for (int a = 0; a < 4; ++a) out.quaternions[4 * i + a] += (g_qn[a] - qn[a] * dot) / norm;
      for (int c = 0; c < 3; ++c) out.colours[3 * i + c] += gf[c];
      out.confidences[i] += gf[4];
      out.opacities[i] += g_opacities[n];
    }
  });
}

}  // namespace asr
