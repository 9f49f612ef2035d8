// Tile-based front-to-back compositing of projected Gaussian surfels on the CPU, with
// hand-written gradients (as in the 3DGS rasteriser): binning splats into 16x16 tiles in
// depth order, compositing each tile's splats over their pixel boxes with an early stop
// at transmittance kTransmittanceMin, and the backward pass.
// Tiles run in parallel on torch's intra-op pool, so torch.set_num_threads sets them.
#pragma once

#include <torch/extension.h>

#include <ATen/Parallel.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <utility>
#include <vector>

namespace asr {


constexpr int64_t kTile = 16;
constexpr double kAlphaMin = 1.0 / 255.0;
constexpr double kAlphaMax = 0.99;
constexpr double kTransmittanceMin = 1e-4;

struct Layout {
  int64_t cameras, width, height, tiles_x, tiles_y;
  int64_t tiles() const { return cameras * tiles_x * tiles_y; }
};

Layout layout_of(int64_t cameras, int64_t width, int64_t height) {
  return {cameras, width, height, (width + kTile - 1) / kTile, (height + kTile - 1) / kTile};
}

// The pixel box [x0, x1] x [y0, y1] where a splat's alpha can reach kAlphaMin; false when empty.
template <typename T>
bool pixel_box(const T* centre, int64_t half, const Layout& l, int64_t box[4]) {
  if (half < 0 || !std::isfinite(static_cast<double>(centre[0])) || !std::isfinite(static_cast<double>(centre[1])))
    return false;
  const int64_t rx = static_cast<int64_t>(std::nearbyint(centre[0]));
  const int64_t ry = static_cast<int64_t>(std::nearbyint(centre[1]));
  box[0] = std::max<int64_t>(0, rx - half);
  box[1] = std::min<int64_t>(l.width - 1, rx + half);
  box[2] = std::max<int64_t>(0, ry - half);
  box[3] = std::min<int64_t>(l.height - 1, ry + half);
  return box[0] <= box[1] && box[2] <= box[3];
}

// Per tile, the splats whose box touches it, in the order given (front to back): counts
// into ``off`` (tiles + 1 entries, zero), then the list from ``allocate(length)``.
// ``cam`` may be null: every splat is then camera 0's.
template <typename T, typename Allocate>
void bin_into(const T* c, const int64_t* h, const int64_t* cam, const int64_t* ord, int64_t count, const Layout& l,
              int64_t* off, Allocate&& allocate) {
  auto visit = [&](auto&& use) {
    int64_t box[4];
    for (int64_t k = 0; k < count; ++k) {
      const int64_t s = ord[k];
      if (!pixel_box(c + 2 * s, h[s], l, box)) continue;
      const int64_t first = (cam ? cam[s] : 0) * l.tiles_x * l.tiles_y;
      for (int64_t ty = box[2] / kTile; ty <= box[3] / kTile; ++ty)
        for (int64_t tx = box[0] / kTile; tx <= box[1] / kTile; ++tx) use(first + ty * l.tiles_x + tx, s);
    }
  };
  visit([&](int64_t tile, int64_t) { ++off[tile + 1]; });
  for (int64_t t = 0; t < l.tiles(); ++t) off[t + 1] += off[t];
  int64_t* list = allocate(off[l.tiles()]);
  std::vector<int64_t> fill(off, off + l.tiles());
  visit([&](int64_t tile, int64_t s) { list[fill[tile]++] = s; });
}

template <typename T>
std::pair<torch::Tensor, torch::Tensor> bin(const torch::Tensor& centres, const torch::Tensor& half,
                                            const torch::Tensor& camera, const torch::Tensor& order,
                                            const Layout& l) {
  auto offsets = torch::zeros({l.tiles() + 1}, torch::kInt64);
  torch::Tensor ids;
  bin_into(centres.data_ptr<T>(), half.data_ptr<int64_t>(), camera.data_ptr<int64_t>(), order.data_ptr<int64_t>(),
           order.numel(), l, offsets.data_ptr<int64_t>(), [&](int64_t length) {
             ids = torch::empty({length}, torch::kInt64);
             return ids.data_ptr<int64_t>();
           });
  return {offsets, ids};
}

template <typename T>
struct Splats {
  const T *centres, *conics, *opacities, *features;
  const int64_t* half;
  int64_t channels;
};

// A pair's alpha and the pieces its gradient needs; alpha 0 when the pair does not count.
// The pixel lies in the splat's box (its Span), outside which alpha stays below kAlphaMin.
struct Pair {
  double alpha, gauss, dx, dy;
  bool clamped, curved;
};

// ``cut``: a power below it gives alpha 0 without the exponential (see alpha_cut).
template <typename T>
inline __attribute__((always_inline)) Pair pair_at(const Splats<T>& s, int64_t i, int64_t px, int64_t py, T cut) {
  const T dx = static_cast<T>(px) - s.centres[2 * i], dy = static_cast<T>(py) - s.centres[2 * i + 1];
  const T* q = s.conics + 3 * i;
  const T power = T(-0.5) * (q[0] * dx * dx + T(2) * q[1] * dx * dy + q[2] * dy * dy);
  if (power < cut) return {0.0, 0.0, 0.0, 0.0, false, true};
  const bool curved = power <= T(0);
  const T gauss = std::exp(curved ? power : T(0));
  const T raw = s.opacities[i] * gauss;
  const bool clamped = raw > T(kAlphaMax);
  const double alpha = clamped ? kAlphaMax : static_cast<double>(raw);
  return {raw < T(kAlphaMin) ? 0.0 : alpha, static_cast<double>(gauss), static_cast<double>(dx),
          static_cast<double>(dy), clamped, curved};
}

// The power below which opacity x exp(power) is surely under kAlphaMin, with a margin
// of 1e-3 for rounding, so that skipping the exponential there changes no alpha.
template <typename T>
T alpha_cut(T opacity) {
  return std::log(T(kAlphaMin) / opacity) - T(1e-3);
}

// A splat's pixels within one tile, as tile-local rows and columns [x0, x1) x [y0, y1).
struct Span {
  int64_t x0, x1, y0, y1;
};

struct Tile {
  int64_t camera, x, y;  // the tile's first pixel
};

Tile tile_at(const Layout& l, int64_t tile) {
  const int64_t per_camera = l.tiles_x * l.tiles_y;
  return {tile / per_camera, (tile % per_camera) % l.tiles_x * kTile, (tile % per_camera) / l.tiles_x * kTile};
}

template <typename T>
Span span_in(const Splats<T>& s, int64_t i, const Tile& t, const Layout& l) {
  const int64_t rx = static_cast<int64_t>(std::nearbyint(s.centres[2 * i]));
  const int64_t ry = static_cast<int64_t>(std::nearbyint(s.centres[2 * i + 1]));
  const int64_t h = s.half[i];
  const int64_t w = std::min(kTile, l.width - t.x), ht = std::min(kTile, l.height - t.y);
  return {std::max<int64_t>(0, rx - h - t.x), std::min<int64_t>(w, rx + h + 1 - t.x),
          std::max<int64_t>(0, ry - h - t.y), std::min<int64_t>(ht, ry + h + 1 - t.y)};
}

int64_t pixel_of(const Layout& l, const Tile& t, int64_t x, int64_t y) {
  return (t.camera * l.height + t.y + y) * l.width + t.x + x;
}

// A tile's accumulators, reused from tile to tile. ``open``: per tile row, a bit per pixel still
// compositing (transmittance above kTransmittanceMin), so that a splat visits only those.
struct TileScratch {
  std::vector<double> sum, transmittance;
  std::vector<int64_t> last_entry;
  uint32_t open[kTile];
  explicit TileScratch(int64_t channels)
      : sum(kTile * kTile * channels), transmittance(kTile * kTile), last_entry(kTile * kTile), open{} {}
};

static_assert(kTile <= 32, "a tile row's open pixels are the bits of a uint32_t");

// The bits of columns [x0, x1) of a tile row.
inline uint32_t columns(int64_t x0, int64_t x1) {
  return x1 <= x0 ? 0u : static_cast<uint32_t>(((uint64_t{1} << (x1 - x0)) - 1) << x0);
}

// One tile's splats in depth order, each over the pixels of its box in the tile, so that
// the work grows with the (pixel, splat) pairs in the boxes, not with list length x tile area.
template <typename T>
void composite_tile(const Splats<T>& s, const Layout& l, int64_t tile, const int64_t* off, const int64_t* list,
                    T* out, double* final_transmittance, int64_t* last, TileScratch& scratch) {
  auto& [sum, transmittance, last_entry, open_bits] = scratch;
  const Tile t = tile_at(l, tile);
  const int64_t w = std::min(kTile, l.width - t.x), h = std::min(kTile, l.height - t.y);
  std::fill(sum.begin(), sum.end(), 0.0), std::fill(transmittance.begin(), transmittance.end(), 1.0);
  std::fill(last_entry.begin(), last_entry.end(), -1);
  for (int64_t y = 0; y < kTile; ++y) open_bits[y] = y < h ? columns(0, w) : 0u;
  int64_t open = w * h;
  for (int64_t k = off[tile]; k < off[tile + 1] && open > 0; ++k) {
    const int64_t i = list[k];
    const Span b = span_in(s, i, t, l);
    const T* f = s.features + i * s.channels;
    const T cut = alpha_cut(s.opacities[i]);
    const uint32_t span_bits = columns(b.x0, b.x1);
    for (int64_t y = b.y0; y < b.y1; ++y)
      for (uint32_t left = open_bits[y] & span_bits; left; left &= left - 1) {  // open pixels, left to right
        const int64_t x = __builtin_ctz(left), p = y * kTile + x;
        const Pair pair = pair_at(s, i, t.x + x, t.y + y, cut);
        if (pair.alpha == 0.0) continue;
        const double next = transmittance[p] * (1.0 - pair.alpha);
        if (next < kTransmittanceMin) {
          open_bits[y] &= ~(1u << x), --open;
          continue;
        }
        const double weight = pair.alpha * transmittance[p];
        for (int64_t c = 0; c < s.channels; ++c) sum[p * s.channels + c] += weight * f[c];
        transmittance[p] = next, last_entry[p] = k;
      }
  }
  for (int64_t y = 0; y < h; ++y)
    for (int64_t x = 0; x < w; ++x) {
      const int64_t p = y * kTile + x, pixel = pixel_of(l, t, x, y);
      for (int64_t c = 0; c < s.channels; ++c) out[pixel * s.channels + c] = static_cast<T>(sum[p * s.channels + c]);
      final_transmittance[pixel] = transmittance[p], last[pixel] = last_entry[p];
    }
}

// Every tile of the layout, in parallel.
template <typename T>
void composite(const Splats<T>& s, const Layout& l, const int64_t* off, const int64_t* list, T* out,
               double* final_transmittance, int64_t* last) {
  at::parallel_for(0, l.tiles(), 1, [&](int64_t begin, int64_t end) {
    TileScratch scratch(s.channels);
    for (int64_t tile = begin; tile < end; ++tile)
      composite_tile(s, l, tile, off, list, out, final_transmittance, last, scratch);
  });
}

// Per tile-list entry, the gradient of the loss on that splat from its tile's pixels:
// d centre (2), d conic (3), d opacity (1), d features (F). Back to front, each pixel's
// transmittance before a splat recovered from the one after it (as 3DGS does).
// ``grad_entries`` holds zeros on entry: entries after the last that any pixel took in stay so.
template <typename T>
void composite_backward(const Splats<T>& s, const Layout& l, const int64_t* off, const int64_t* list,
                        const double* final_transmittance, const int64_t* last, const T* grad_out,
                        T* grad_entries) {
  const int64_t stride = 6 + s.channels;
  at::parallel_for(0, l.tiles(), 1, [&](int64_t begin, int64_t end) {
    constexpr int64_t kPixels = kTile * kTile;
    std::vector<double> later(kPixels * s.channels), transmittance(kPixels), acc(stride);
    std::vector<int64_t> last_entry(kPixels), pixels(kPixels);
    for (int64_t tile = begin; tile < end; ++tile) {
      const Tile t = tile_at(l, tile);
      const int64_t w = std::min(kTile, l.width - t.x), h = std::min(kTile, l.height - t.y);
      std::fill(later.begin(), later.end(), 0.0), std::fill(last_entry.begin(), last_entry.end(), -1);
      int64_t newest = -1;  // the last entry any pixel of the tile took in
      for (int64_t y = 0; y < h; ++y)
        for (int64_t x = 0; x < w; ++x) {
          const int64_t p = y * kTile + x, pixel = pixel_of(l, t, x, y);
          pixels[p] = pixel, transmittance[p] = final_transmittance[pixel], last_entry[p] = last[pixel];
          newest = std::max(newest, last_entry[p]);
        }
      for (int64_t k = std::min(off[tile + 1] - 1, newest); k >= off[tile]; --k) {
        const int64_t i = list[k];
        const Span b = span_in(s, i, t, l);
        const T* f = s.features + i * s.channels;
        const T* q = s.conics + 3 * i;
        const double opacity = static_cast<double>(s.opacities[i]);
        const T cut = alpha_cut(s.opacities[i]);
        std::fill(acc.begin(), acc.end(), 0.0);
        for (int64_t y = b.y0; y < b.y1; ++y)
          for (int64_t x = b.x0; x < b.x1; ++x) {
            const int64_t p = y * kTile + x;
            if (k > last_entry[p]) continue;
            const Pair pair = pair_at(s, i, t.x + x, t.y + y, cut);
            if (pair.alpha == 0.0) continue;
            const double before = transmittance[p] / (1.0 - pair.alpha), weight = pair.alpha * before;
            const T* g = grad_out + pixels[p] * s.channels;
            double* behind = later.data() + p * s.channels;
            double d_alpha = 0.0;
            for (int64_t c = 0; c < s.channels; ++c) {
              acc[6 + c] += weight * g[c];
              d_alpha += g[c] * (before * f[c] - behind[c] / (1.0 - pair.alpha));
              behind[c] += weight * f[c];
            }
            transmittance[p] = before;
            if (pair.clamped) continue;
            acc[5] += d_alpha * pair.gauss;
            if (!pair.curved) continue;
            const double d_power = d_alpha * opacity * pair.gauss;
            acc[0] += d_power * (q[0] * pair.dx + q[1] * pair.dy);
            acc[1] += d_power * (q[1] * pair.dx + q[2] * pair.dy);
            acc[2] += d_power * -0.5 * pair.dx * pair.dx;
            acc[3] += d_power * -pair.dx * pair.dy;
            acc[4] += d_power * -0.5 * pair.dy * pair.dy;
          }
        T* out = grad_entries + k * stride;
        for (int64_t n = 0; n < stride; ++n) out[n] = static_cast<T>(acc[n]);
      }
    }
  });
}

}  // namespace asr
