// Internal: 8-connected component labelling with a caller-given joining rule (the speck rejection;
// the reference of the cluster components' run-based labelling in its test); and a linear-time
// selection shared by the door fit's and the finder's robust noise estimates.
#pragma once

#include <algorithm>
#include <cstddef>
#include <vector>

namespace armeye::detail {

/// Labels the 8-connected components of the pixels for which active(i) holds (i = row * cols +
/// col), inside rows [r0, r1) and columns [c0, c1) of a rows x cols image; two neighbouring
/// active pixels join when joins(i, j) holds. Writes labels for the rectangle into `labels`
/// ((c1 - c0) * (r1 - r0) ints, row-major, index (r - r0) * (c1 - c0) + (c - c0)): -1 for inactive
/// pixels, else 0..n-1 in raster order of each component's first pixel. Returns n.
template <typename Active, typename Joins>
int LabelComponents8(int cols, int r0, int r1, int c0, int c1, Active&& active, Joins&& joins,
                     int* labels) {
  const int w = c1 - c0, h = r1 - r0;
  if (w <= 0 || h <= 0) return 0;
  // labels[k] first holds the parent in a union-find forest (-1 = inactive). Roots are the
  // smallest index of their set (= the set's first pixel in raster order).
  int* parent = labels;
  std::fill(parent, parent + w * h, -1);
  auto find = [&](int a) {
    while (parent[a] != a) {
      int& p = parent[a];
      p = parent[p];  // path halving
      a = p;
    }
    return a;
  };
  auto unite = [&](int a, int b) {
    a = find(a);
    b = find(b);
    if (a < b) {
      parent[b] = a;
    } else if (b < a) {
      parent[a] = b;
    }
  };
  auto on = [&](int k) { return parent[k] >= 0; };
  for (int r = 0; r < h; ++r) {
    for (int c = 0; c < w; ++c) {
      const int k = r * w + c, i = (r + r0) * cols + (c + c0);
      if (!active(i)) continue;
      parent[k] = k;
      // Already visited neighbours: W, NW, N, NE.
      if (c > 0 && on(k - 1) && joins(i, i - 1)) unite(k, k - 1);
      if (r > 0) {
        const int up = k - w, iup = i - cols;
        if (c > 0 && on(up - 1) && joins(i, iup - 1)) unite(k, up - 1);
        if (on(up) && joins(i, iup)) unite(k, up);
        if (c + 1 < w && on(up + 1) && joins(i, iup + 1)) unite(k, up + 1);
      }
    }
  }
  // Roots precede their members: one raster pass points every member at its root, a second
  // turns parents into compact labels in place (a root takes the next label, a member copies
  // the label already written into its root's slot).
  const int n = w * h;
  for (int k = 0; k < n; ++k)
    if (on(k)) parent[k] = parent[parent[k]];
  int next = 0;
  for (int k = 0; k < n; ++k) {
    const int p = parent[k];
    if (p < 0) continue;
    parent[k] = p == k ? next++ : parent[p];
  }
  return next;
}

/// The value std::nth_element would place at position k (< v.size()) of the non-negative, finite
/// values v, exactly, from a histogram over [0, max v] and a selection among the values of the
/// one bin that holds it: linear passes instead of nth_element's partitions. v is unchanged;
/// `scratch` holds that bin's values.
inline float SelectNonNegative(const std::vector<float>& v, std::size_t k,
                               std::vector<float>* scratch) {
  constexpr int kBins = 1024;
  float hi = 0.0f;
  for (const float e : v) hi = std::max(hi, e);
  const float scale = hi > 0.0f ? kBins / hi : 0.0f;
  auto bin = [&](float e) { return std::min(kBins - 1, static_cast<int>(e * scale)); };
  std::vector<int> hist(kBins, 0);
  for (const float e : v) ++hist[static_cast<std::size_t>(bin(e))];
  std::size_t below = 0;
  int b = 0;
  while (below + static_cast<std::size_t>(hist[static_cast<std::size_t>(b)]) <= k)
    below += static_cast<std::size_t>(hist[static_cast<std::size_t>(b++)]);
  scratch->clear();
  for (const float e : v)
    if (bin(e) == b) scratch->push_back(e);
  auto kth = scratch->begin() + static_cast<std::ptrdiff_t>(k - below);
  std::nth_element(scratch->begin(), kth, scratch->end());
  return *kth;
}

}  // namespace armeye::detail
