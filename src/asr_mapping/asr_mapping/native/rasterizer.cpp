// Bindings of the native code: compositing (forward, backward) of splats that PyTorch
// projected; a whole render without gradients (projection here too), which viewpoint
// scoring and evaluation use; and viewpoint scoring's rays through the voxel map.
#include <torch/extension.h>

#include <vector>

#include "composite.h"
#include "projection.h"
#include "rays.h"

namespace {

using namespace asr;

void check_inputs(const torch::Tensor& centres, const torch::Tensor& conics, const torch::Tensor& opacities,
                  const torch::Tensor& features, const torch::Tensor& half, const torch::Tensor& camera) {
  const int64_t m = centres.size(0);
  TORCH_CHECK(centres.device().is_cpu(), "the native rasteriser runs on the CPU only");
  TORCH_CHECK(centres.dim() == 2 && centres.size(1) == 2, "centres must be (M, 2)");
  TORCH_CHECK(conics.dim() == 2 && conics.size(0) == m && conics.size(1) == 3, "conics must be (M, 3)");
  TORCH_CHECK(opacities.dim() == 1 && opacities.size(0) == m, "opacities must be (M,)");
  TORCH_CHECK(features.dim() == 2 && features.size(0) == m, "features must be (M, F)");
  TORCH_CHECK(half.size(0) == m && camera.size(0) == m, "half and camera must have M rows");
  TORCH_CHECK(conics.scalar_type() == centres.scalar_type() && opacities.scalar_type() == centres.scalar_type() &&
                  features.scalar_type() == centres.scalar_type(),
              "centres, conics, opacities and features must share one floating type");
}

template <typename T>
Splats<T> splats_of(const torch::Tensor& centres, const torch::Tensor& conics, const torch::Tensor& opacities,
                    const torch::Tensor& features, const torch::Tensor& half) {
  return {centres.data_ptr<T>(), conics.data_ptr<T>(), opacities.data_ptr<T>(), features.data_ptr<T>(),
          half.data_ptr<int64_t>(), features.size(1)};
}

// Composited features (C*H*W, F), and what the backward pass reuses: the tile offsets and
// lists, each pixel's final transmittance and the list entry of its last splat.
std::vector<torch::Tensor> forward(torch::Tensor centres, torch::Tensor conics, torch::Tensor opacities,
                                   torch::Tensor features, torch::Tensor half, torch::Tensor camera,
                                   torch::Tensor order, int64_t cameras, int64_t width, int64_t height) {
  check_inputs(centres, conics, opacities, features, half, camera);
  centres = centres.contiguous(), conics = conics.contiguous(), opacities = opacities.contiguous();
  features = features.contiguous(), half = half.contiguous().to(torch::kInt64);
  camera = camera.contiguous().to(torch::kInt64), order = order.contiguous().to(torch::kInt64);
  const Layout l = layout_of(cameras, width, height);
  const int64_t pixels = cameras * width * height;
  auto out = torch::zeros({pixels, features.size(1)}, features.options());
  auto final_transmittance = torch::ones({pixels}, torch::kFloat64);
  auto last = torch::full({pixels}, -1, torch::kInt64);
  std::vector<torch::Tensor> result;
  AT_DISPATCH_FLOATING_TYPES(centres.scalar_type(), "asr_composite", [&] {
    auto [offsets, list] = bin<scalar_t>(centres, half, camera, order, l);
    composite(splats_of<scalar_t>(centres, conics, opacities, features, half), l, offsets.data_ptr<int64_t>(),
              list.data_ptr<int64_t>(), out.data_ptr<scalar_t>(), final_transmittance.data_ptr<double>(),
              last.data_ptr<int64_t>());
    result = {out, offsets, list, final_transmittance, last};
  });
  return result;
}

// Per tile-list entry gradients (L, 6 + F): the caller sums them per splat.
torch::Tensor backward(torch::Tensor grad_out, torch::Tensor centres, torch::Tensor conics, torch::Tensor opacities,
                       torch::Tensor features, torch::Tensor half, torch::Tensor offsets, torch::Tensor list,
                       torch::Tensor final_transmittance, torch::Tensor last, int64_t cameras, int64_t width,
                       int64_t height) {
  centres = centres.contiguous(), conics = conics.contiguous(), opacities = opacities.contiguous();
  features = features.contiguous(), half = half.contiguous().to(torch::kInt64);
  grad_out = grad_out.contiguous().to(features.scalar_type());
  const Layout l = layout_of(cameras, width, height);
  auto grads = torch::zeros({list.size(0), 6 + features.size(1)}, features.options());
  AT_DISPATCH_FLOATING_TYPES(centres.scalar_type(), "asr_composite_backward", [&] {
    composite_backward(splats_of<scalar_t>(centres, conics, opacities, features, half), l,
                       offsets.data_ptr<int64_t>(), list.data_ptr<int64_t>(),
                       final_transmittance.data_ptr<double>(), last.data_ptr<int64_t>(),
                       grad_out.data_ptr<scalar_t>(), grads.data_ptr<scalar_t>());
  });
  return grads;
}


template <typename T>
torch::Tensor from_vector(const std::vector<T>& values, std::vector<int64_t> shape, torch::Dtype dtype) {
  return torch::from_blob(const_cast<T*>(values.data()), shape, dtype).clone();
}

struct SurfelTensors {
  torch::Tensor means, quaternions, scales, colours, opacities, confidences, axes, reach;
};

// ``with_reach``: each surfel's reach computed up front, for a render of many cameras; one camera's
// projection computes it only for the splats it keeps.
SurfelTensors surfel_tensors(torch::Tensor means, torch::Tensor quaternions, torch::Tensor scales,
                             torch::Tensor colours, torch::Tensor opacities, torch::Tensor confidences,
                             bool with_reach = false) {
  TORCH_CHECK(means.device().is_cpu(), "the native rasteriser runs on the CPU only");
  TORCH_CHECK(means.dim() == 2 && means.size(1) == 3, "means must be (N, 3)");
  const int64_t n = means.size(0);
  TORCH_CHECK(quaternions.size(0) == n && scales.size(0) == n && colours.size(0) == n && opacities.size(0) == n &&
                  confidences.size(0) == n, "every surfel field must have N rows");
  const auto dtype = means.scalar_type();
  auto contiguous = [&](const torch::Tensor& t) { return t.to(dtype).contiguous(); };
  SurfelTensors t{contiguous(means), contiguous(quaternions), contiguous(scales), contiguous(colours),
                  contiguous(opacities), contiguous(confidences), torch::empty({n, 3, 3}, means.options()),
                  torch::Tensor()};
  AT_DISPATCH_FLOATING_TYPES(dtype, "asr_axes", [&] {
    quaternion_matrices(t.quaternions.data_ptr<scalar_t>(), n, t.axes.data_ptr<scalar_t>());
    if (!with_reach) return;
    t.reach = torch::empty({n}, means.options());
    const scalar_t* opacity = t.opacities.data_ptr<scalar_t>();
    scalar_t* reach = t.reach.data_ptr<scalar_t>();
    at::parallel_for(0, n, 4096, [&](int64_t begin, int64_t end) {
      for (int64_t i = begin; i < end; ++i) reach[i] = reach_of(opacity[i]);
    });
  });
  return t;
}

template <typename T>
SurfelArrays<T> arrays_of(const SurfelTensors& t) {
  return {t.means.data_ptr<T>(),   t.axes.data_ptr<T>(),      t.scales.data_ptr<T>(),        t.colours.data_ptr<T>(),
          t.opacities.data_ptr<T>(), t.confidences.data_ptr<T>(),
          t.reach.defined() ? t.reach.data_ptr<T>() : nullptr, t.means.size(0)};
}

// Views of C cameras: rotations (C, 3, 3) and positions (C, 3) in the surfels' type, intrinsics (C, 4) fx fy cx cy.
template <typename T>
std::vector<View<T>> views_of(torch::Tensor rotations, torch::Tensor positions, torch::Tensor intrinsics,
                              int64_t width, int64_t height) {
  const int64_t cameras = rotations.size(0);
  TORCH_CHECK(rotations.dim() == 3 && positions.size(0) == cameras && intrinsics.size(0) == cameras &&
                  intrinsics.size(1) == 4, "rotations, positions and intrinsics must have one row per camera");
  rotations = rotations.to(c10::CppTypeToScalarType<T>::value).contiguous();
  positions = positions.to(c10::CppTypeToScalarType<T>::value).contiguous();
  intrinsics = intrinsics.to(torch::kFloat64).contiguous();
  std::vector<View<T>> views(cameras);
  const double* k = intrinsics.data_ptr<double>();
  for (int64_t c = 0; c < cameras; ++c) {
    View<T>& v = views[c];
    std::copy_n(rotations.data_ptr<T>() + 9 * c, 9, v.rotation);
    std::copy_n(positions.data_ptr<T>() + 3 * c, 3, v.position);
    const double fx = k[4 * c], fy = k[4 * c + 1], cx = k[4 * c + 2], cy = k[4 * c + 3];
    v.fx = T(fx), v.fy = T(fy), v.cx = T(cx), v.cy = T(cy);
    v.limit_x = T(kFrustumMargin * std::max(cx + 0.5, width - 0.5 - cx) / fx);
    v.limit_y = T(kFrustumMargin * std::max(cy + 0.5, height - 0.5 - cy) / fy);
  }
  return views;
}

// Cameras per thread from which a render goes camera by camera (render_views); with
// fewer, one camera's tiles share the threads (project_views, then bin and composite).
constexpr int64_t kCamerasPerThread = 4;

// The composited maps (C*H*W, 9) of surfels seen from C cameras, without gradients.
torch::Tensor render(torch::Tensor means, torch::Tensor quaternions, torch::Tensor scales, torch::Tensor colours,
                     torch::Tensor opacities, torch::Tensor confidences, torch::Tensor rotations,
                     torch::Tensor positions, torch::Tensor intrinsics, int64_t width, int64_t height, double near,
                     double dilation) {
  const int64_t cameras = rotations.size(0);
  const SurfelTensors surfels =
      surfel_tensors(means, quaternions, scales, colours, opacities, confidences, /*with_reach=*/cameras > 1);
  const Layout l = layout_of(cameras, width, height);
  torch::Tensor out;
  AT_DISPATCH_FLOATING_TYPES(surfels.means.scalar_type(), "asr_render", [&] {
    using T = scalar_t;
    const auto views = views_of<T>(rotations, positions, intrinsics, width, height);
    out = torch::zeros({cameras * width * height, kFeatures}, surfels.means.options());
    if (cameras >= kCamerasPerThread * at::get_num_threads()) {
      render_views(arrays_of<T>(surfels), views, width, height, T(near), T(dilation), out.data_ptr<T>());
      return;
    }
    const SplatList<T> splats = project_views(arrays_of<T>(surfels), views, l, T(near), T(dilation));
    const int64_t m = static_cast<int64_t>(splats.depths.size());
    auto centres = from_vector(splats.centres, {m, 2}, surfels.means.scalar_type());
    auto half = from_vector(splats.half, {m}, torch::kInt64);
    auto camera = from_vector(splats.camera, {m}, torch::kInt64);
    auto [offsets, list] = bin<T>(centres, half, camera, from_vector(splats.order, {m}, torch::kInt64), l);
    const Splats<T> view{centres.data_ptr<T>(), splats.conics.data(), splats.opacities.data(),
                         splats.features.data(), half.data_ptr<int64_t>(), kFeatures};
    auto transmittance = torch::empty({cameras * width * height}, torch::kFloat64);
    auto last = torch::empty({cameras * width * height}, torch::kInt64);
    composite(view, l, offsets.data_ptr<int64_t>(), list.data_ptr<int64_t>(), out.data_ptr<T>(),
              transmittance.data_ptr<double>(), last.data_ptr<int64_t>());
  });
  return out;
}

// One camera's splats for the differentiable path: centres, conics, opacities, features
// (what gradients flow to), box half-sizes, depths and the surfel ids they come from.
std::vector<torch::Tensor> project(torch::Tensor means, torch::Tensor quaternions, torch::Tensor scales,
                                   torch::Tensor colours, torch::Tensor opacities, torch::Tensor confidences,
                                   torch::Tensor rotation, torch::Tensor position, torch::Tensor intrinsics,
                                   int64_t width, int64_t height, double near, double dilation) {
  const SurfelTensors surfels = surfel_tensors(means, quaternions, scales, colours, opacities, confidences);
  const auto dtype = surfels.means.scalar_type();
  std::vector<torch::Tensor> out;
  AT_DISPATCH_FLOATING_TYPES(dtype, "asr_project", [&] {
    using T = scalar_t;
    const auto views = views_of<T>(rotation.unsqueeze(0), position.unsqueeze(0), intrinsics.unsqueeze(0), width,
                                   height);
    const SplatList<T> splats = project_views(arrays_of<T>(surfels), views, layout_of(1, width, height), T(near),
                                              T(dilation));
    const int64_t m = static_cast<int64_t>(splats.depths.size());
    out = {from_vector(splats.centres, {m, 2}, dtype), from_vector(splats.conics, {m, 3}, dtype),
           from_vector(splats.opacities, {m}, dtype),  from_vector(splats.features, {m, kFeatures}, dtype),
           from_vector(splats.half, {m}, torch::kInt64), from_vector(splats.depths, {m}, dtype),
           from_vector(splats.ids, {m}, torch::kInt64)};
  });
  return out;
}

// The surfels' gradients (means, quaternions, scales, colours, opacities, confidences) from
// those of one camera's splats.
std::vector<torch::Tensor> project_gradients(torch::Tensor means, torch::Tensor quaternions, torch::Tensor scales,
                                            torch::Tensor colours, torch::Tensor opacities,
                                            torch::Tensor confidences, torch::Tensor rotation,
                                            torch::Tensor position, torch::Tensor intrinsics, int64_t width,
                                            int64_t height, double dilation, torch::Tensor ids,
                                            torch::Tensor g_centres, torch::Tensor g_conics,
                                            torch::Tensor g_opacities, torch::Tensor g_features) {
  const SurfelTensors surfels = surfel_tensors(means, quaternions, scales, colours, opacities, confidences);
  const auto options = surfels.means.options();
  const int64_t n = surfels.means.size(0);
  std::vector<torch::Tensor> grads = {torch::zeros({n, 3}, options), torch::zeros({n, 4}, options),
                                      torch::zeros({n, 2}, options), torch::zeros({n, 3}, options),
                                      torch::zeros({n}, options),    torch::zeros({n}, options)};
  ids = ids.to(torch::kInt64).contiguous();
  auto prepared = [&](const torch::Tensor& g) { return g.to(surfels.means.scalar_type()).contiguous(); };
  g_centres = prepared(g_centres), g_conics = prepared(g_conics), g_opacities = prepared(g_opacities);
  g_features = prepared(g_features);
  AT_DISPATCH_FLOATING_TYPES(surfels.means.scalar_type(), "asr_project_backward", [&] {
    using T = scalar_t;
    const auto views = views_of<T>(rotation.unsqueeze(0), position.unsqueeze(0), intrinsics.unsqueeze(0), width,
                                   height);
    asr::project_backward(arrays_of<T>(surfels), surfels.quaternions.data_ptr<T>(), views[0], ids.data_ptr<int64_t>(),
                          ids.numel(), g_centres.data_ptr<T>(), g_conics.data_ptr<T>(), g_opacities.data_ptr<T>(),
                          g_features.data_ptr<T>(), T(dilation),
                          SurfelGrads<T>{grads[0].data_ptr<T>(), grads[1].data_ptr<T>(), grads[2].data_ptr<T>(),
                                         grads[3].data_ptr<T>(), grads[4].data_ptr<T>(), grads[5].data_ptr<T>()});
  });
  return grads;
}

// Per camera: frontier voxels seen, the exploration term, and the ROIs reached (ids
// concatenated, with a count per camera).
std::vector<torch::Tensor> march(torch::Tensor states, torch::Tensor frontier, torch::Tensor roi_id,
                                 std::vector<int64_t> shape, std::vector<double> origin, double resolution,
                                 torch::Tensor directions, torch::Tensor origins, torch::Tensor t,
                                 torch::Tensor surface, bool volume) {
  TORCH_CHECK(shape.size() == 3 && origin.size() == 3, "the grid's shape and origin have three entries");
  const int64_t cells = shape[0] * shape[1] * shape[2] + 1;
  TORCH_CHECK(states.numel() == cells && frontier.numel() == cells && roi_id.numel() == cells,
              "states, frontier and roi_id must hold every voxel and one outside cell");
  states = states.to(torch::kInt8).contiguous(), frontier = frontier.to(torch::kBool).contiguous();
  roi_id = roi_id.to(torch::kInt64).contiguous(), directions = directions.to(torch::kFloat64).contiguous();
  origins = origins.to(torch::kFloat64).contiguous(), t = t.to(torch::kFloat64).contiguous();
  surface = surface.to(torch::kFloat32).contiguous();
  const int64_t cameras = directions.size(0), rays = directions.size(1);
  TORCH_CHECK(directions.dim() == 3 && directions.size(2) == 3 && origins.size(0) == cameras &&
                  surface.size(0) == cameras && surface.size(1) == rays,
              "directions (C, R, 3), origins (C, 3) and surface (C, R) must agree");
  Grid g{states.data_ptr<int8_t>(), frontier.data_ptr<bool>(), roi_id.data_ptr<int64_t>(),
         {shape[0], shape[1], shape[2]}, {origin[0], origin[1], origin[2]}, resolution};
  const Rays r{directions.data_ptr<double>(), origins.data_ptr<double>(), t.data_ptr<double>(),
               surface.data_ptr<float>(), cameras, rays, t.numel(), volume};
  const RayScores scores = march_rays(g, r);
  std::vector<int64_t> ids, counts;
  for (const auto& part : scores.roi_ids) {
    ids.insert(ids.end(), part.begin(), part.end());
    counts.push_back(static_cast<int64_t>(part.size()));
  }
  return {from_vector(scores.frontiers, {cameras}, torch::kInt64),
          from_vector(scores.unexplored, {cameras}, torch::kFloat64),
          from_vector(ids, {static_cast<int64_t>(ids.size())}, torch::kInt64),
          from_vector(counts, {cameras}, torch::kInt64)};
}

}  // namespace

PYBIND11_MODULE(TORCH_EXTENSION_NAME, m) {
  m.def("forward", &forward, "composite projected surfels per 16x16 tile, front to back");
  m.def("backward", &backward, "gradients of the composite, per tile-list entry");
  m.def("render", &render, "project and composite surfels for many cameras, without gradients");
  m.def("project", &project, "one camera's splats, for the differentiable path");
  m.def("project_backward", &project_gradients, "gradients of one camera's splats back to the surfels");
  m.def("march", &march, "viewpoint scoring's rays through the voxel map");
}
