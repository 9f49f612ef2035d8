// Viewpoint scoring's rays through the voxel map, as asr_mapping.scoring marches them in
// NumPy (the reference the tests compare with, sample for sample): samples every half
// voxel along each pixel's ray, stopped by the first voxel that is not free or by the
// surfel map's surface, whichever comes first.
#pragma once

#include <torch/extension.h>

#include <ATen/Parallel.h>

#include <algorithm>
#include <cmath>
#include <vector>

namespace asr {

enum Voxel : int8_t { kUnknown = 0, kFree = 1, kOccupied = 2 };

struct Grid {
  const int8_t* states;  // flat, one extra unknown cell at the end for "outside"
  const bool* frontier;
  const int64_t* roi_id;  // -1 where no ROI
  int64_t shape[3];
  double origin[3], resolution;
};

struct Rays {
  const double *directions, *origins, *t;  // (C, R, 3) world directions with unit optical z, (C, 3), (S,)
  const float* surface;                     // (C, R) mapped surface depth along each ray, inf where none
  int64_t cameras, rays, samples;
  bool volume;  // the unknown share of a ray's length instead of whether it ends in unknown space
};

struct RayScores {
  std::vector<int64_t> frontiers;             // per camera, frontier voxels seen
  std::vector<double> unexplored;             // per camera, the exploration term
  std::vector<std::vector<int64_t>> roi_ids;  // per camera, sorted ids of the ROIs its rays reach
};

inline int64_t cell_of(const Grid& g, const double* point) {
  int64_t index[3];
  for (int a = 0; a < 3; ++a) {
    index[a] = static_cast<int64_t>(std::floor((point[a] - g.origin[a]) / g.resolution));
    if (index[a] < 0 || index[a] >= g.shape[a]) return g.shape[0] * g.shape[1] * g.shape[2];  // outside
  }
  return (index[0] * g.shape[1] + index[1]) * g.shape[2] + index[2];
}

// The first sample index whose t reaches the surface less half a voxel (NumPy's searchsorted, left).
inline int64_t surface_sample(const Rays& r, float surface, double resolution) {
  const double limit = static_cast<double>(surface - static_cast<float>(resolution / 2));
  return std::lower_bound(r.t, r.t + r.samples, limit) - r.t;
}

inline RayScores march_rays(const Grid& g, const Rays& r) {
  RayScores out{std::vector<int64_t>(r.cameras), std::vector<double>(r.cameras),
                std::vector<std::vector<int64_t>>(r.cameras)};
  const int64_t cells = g.shape[0] * g.shape[1] * g.shape[2] + 1;
  at::parallel_for(0, r.cameras, 1, [&](int64_t begin, int64_t end) {
    std::vector<int64_t> seen_by(cells, -1), cell(r.samples);
    for (int64_t c = begin; c < end; ++c) {
      const double* o = r.origins + 3 * c;
      double unexplored = 0.0;
      std::vector<int64_t>& rois = out.roi_ids[c];
      for (int64_t ray = 0; ray < r.rays; ++ray) {
        const double* w = r.directions + 3 * (c * r.rays + ray);
        int64_t first = r.samples, occupied = r.samples;
        for (int64_t k = 0; k < r.samples; ++k) {
          const double point[3] = {o[0] + w[0] * r.t[k], o[1] + w[1] * r.t[k], o[2] + w[2] * r.t[k]};
          cell[k] = cell_of(g, point);
          const int8_t state = g.states[cell[k]];
          if (state != kFree && first == r.samples) first = k;
          if (state == kOccupied) {
            occupied = k;
            break;
          }
          if (first < r.samples && !r.volume) break;
        }
        const int64_t at_surface = surface_sample(r, r.surface[c * r.rays + ray], g.resolution);
        const int64_t stop = std::min(first, at_surface);
        for (int64_t k = 0; k < stop; ++k) {
          if (g.frontier[cell[k]] && seen_by[cell[k]] != c) seen_by[cell[k]] = c, ++out.frontiers[c];
          if (g.roi_id[cell[k]] >= 0) rois.push_back(g.roi_id[cell[k]]);
        }
        if (stop < r.samples && g.states[cell[stop]] != kUnknown && g.roi_id[cell[stop]] >= 0)
          rois.push_back(g.roi_id[cell[stop]]);
        const bool ends_unknown = first < at_surface && g.states[cell[first]] == kUnknown;
        if (!ends_unknown) continue;
        if (!r.volume) {
          unexplored += 1.0;
          continue;
        }
        const int64_t hidden = std::min(occupied, at_surface);  // the samples before a wall or the surface
        int64_t unknown = 0;
        for (int64_t k = 0; k < hidden; ++k) unknown += g.states[cell[k]] == kUnknown;
        unexplored += static_cast<double>(unknown) / static_cast<double>(r.samples);
      }
      out.unexplored[c] = unexplored / static_cast<double>(r.rays);
      std::sort(rois.begin(), rois.end());
      rois.erase(std::unique(rois.begin(), rois.end()), rois.end());
    }
  });
  return out;
}

}  // namespace asr
