// Boykov-Kolmogorov's libmaxflow (GPL, Debian libmaxflow-dev) as a test and benchmark PEER of
// armeye's own grid max-flow. Only tests/ and bench/ include this; the product never links it.
#pragma once

#include <cmath>
#include <cstdint>
#include <memory>
#include <random>
#include <vector>

#include <maxflow/graph.h>

#include "armeye/perception/maxflow_grid.hpp"

namespace armeye::testing {

/// The libmaxflow peer with its memory kept between solves (Graph::reset), so that repeated
/// solves in a benchmark loop pay neither allocation nor page faults, as GridMaxFlow does not.
template <typename Cap>
class BkPeer {
 public:
  using G = maxflow::Graph<Cap, Cap, Cap>;
  /// Builds the graph (add_node, add_tweights, add_edge for each neighbour pair) and solves it;
  /// returns the flow and fills source_side (1 = SOURCE; free nodes counted as sink, as
  /// GridMaxFlow does).
  double Solve(const GridGraph8<Cap>& g, std::vector<std::uint8_t>* source_side = nullptr) {
    const int w = g.width, h = g.height, n = w * h;
    if (n > capacity_) {  // sized once: n nodes, 4 undirected edges per node
      graph_ = std::make_unique<G>(n, 4 * n);
      capacity_ = n;
    }
    graph_->reset();
    graph_->add_node(n);
    for (int y = 0; y < h; ++y) {
      for (int x = 0; x < w; ++x) {
        const int i = y * w + x;
        graph_->add_tweights(i, g.source_cap[static_cast<std::size_t>(i)],
                             g.sink_cap[static_cast<std::size_t>(i)]);
        for (int k = 4; k < 8; ++k) {  // each undirected neighbour pair once
          const int nx = x + kGridDx[k], ny = y + kGridDy[k];
          if (nx < 0 || ny < 0 || nx >= w || ny >= h) continue;
          const int j = ny * w + nx;
          const Cap c = g.arc_cap[static_cast<std::size_t>(i) * 8 + static_cast<std::size_t>(k)];
          const Cap r =
              g.arc_cap[static_cast<std::size_t>(j) * 8 + static_cast<std::size_t>(GridReverse(k))];
          if (c != Cap(0) || r != Cap(0)) graph_->add_edge(i, j, c, r);
        }
      }
    }
    const double flow = static_cast<double>(graph_->maxflow());
    if (source_side) {
      source_side->assign(static_cast<std::size_t>(n), 0);
      for (int i = 0; i < n; ++i) {
        (*source_side)[static_cast<std::size_t>(i)] = graph_->what_segment(i, G::SINK) == G::SOURCE;
      }
    }
    return flow;
  }

 private:
  std::unique_ptr<G> graph_;
  int capacity_ = 0;
};

template <typename Cap>
double BkMaxFlow(const GridGraph8<Cap>& g, std::vector<std::uint8_t>* source_side = nullptr) {
  BkPeer<Cap> peer;
  return peer.Solve(g, source_side);
}

/// A segmentation-like graph: a noisy image of `objects` soft-edged blobs on a textured
/// background; unaries -ln of two Gaussian intensity models, contrast-sensitive 8-connected
/// pairwise terms exp(-d^2 / (2 s^2)) / |q_i - q_j| scaled by lambda, and hard seeds (a disc in
/// one blob as source, the image border as sink) with Boykov-Jolly's K.
inline GridGraph8<float> SegmentationLikeGraph(int w, int h, std::uint32_t seed, int objects,
                                               float lambda, float noise) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  std::normal_distribution<float> nz(0.0f, noise);
  std::vector<float> img(static_cast<std::size_t>(w * h));
  struct Blob {
    float cx, cy, r, v;
  };
  std::vector<Blob> blobs;
  for (int b = 0; b < objects; ++b) {
    blobs.push_back({w * (0.15f + 0.7f * u(rng)), h * (0.15f + 0.7f * u(rng)),
                     std::min(w, h) * (0.08f + 0.12f * u(rng)), 0.55f + 0.4f * u(rng)});
  }
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      float v = 0.3f + 0.1f * std::sin(x * 0.21f) * std::cos(y * 0.17f);
      for (const Blob& b : blobs) {
        const float d = std::hypot(x - b.cx, y - b.cy);
        if (d < b.r) v = b.v + 0.05f * std::sin((x + y) * 0.5f);
      }
      img[static_cast<std::size_t>(y * w + x)] = v + nz(rng);
    }
  }
  GridGraph8<float> g(w, h);
  const Blob& t = blobs[0];
  const float sigma = 0.08f;
  float kmax = 0.0f;
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const int i = y * w + x;
      float sum = 0.0f;
      for (int k = 0; k < 8; ++k) {
        const int nx = x + kGridDx[k], ny = y + kGridDy[k];
        if (nx < 0 || ny < 0 || nx >= w || ny >= h) continue;
        const float d =
            img[static_cast<std::size_t>(i)] - img[static_cast<std::size_t>(ny * w + nx)];
        const float c = lambda * std::exp(-d * d / (2 * sigma * sigma)) /
                        ((kGridDx[k] != 0 && kGridDy[k] != 0) ? 1.41421356f : 1.0f);
        g.arc_cap[static_cast<std::size_t>(i) * 8 + static_cast<std::size_t>(k)] = c;
        sum += c;
      }
      kmax = std::max(kmax, sum);
      const float v = img[static_cast<std::size_t>(i)];
      const float fo = (v - t.v) * (v - t.v) / (2 * 0.1f * 0.1f);
      const float bo = (v - 0.3f) * (v - 0.3f) / (2 * 0.15f * 0.15f) + 0.4f;
      g.sink_cap[static_cast<std::size_t>(i)] = fo;    // cost of object label
      g.source_cap[static_cast<std::size_t>(i)] = bo;  // cost of background label
    }
  }
  const float K = 1.0f + kmax;
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const std::size_t i = static_cast<std::size_t>(y * w + x);
      if (std::hypot(x - t.cx, y - t.cy) < 0.4f * t.r) {
        g.source_cap[i] = K;
        g.sink_cap[i] = 0.0f;
      } else if (x < 2 || y < 2 || x >= w - 2 || y >= h - 2) {
        g.source_cap[i] = 0.0f;
        g.sink_cap[i] = K;
      }
    }
  }
  return g;
}

}  // namespace armeye::testing
