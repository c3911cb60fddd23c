// Internal: 8-connected component labelling with a caller-given joining rule, shared by the
// cluster components (step 3), the merging of handle components and the speck rejection.
#pragma once

#include <numeric>
#include <vector>

namespace armeye::detail {

/// Union-find over pixel indices.
class DisjointSets {
 public:
  explicit DisjointSets(int n) : parent_(static_cast<std::size_t>(n)) {
    std::iota(parent_.begin(), parent_.end(), 0);
  }
  int Find(int a) {
    while (parent_[static_cast<std::size_t>(a)] != a) {
      int& p = parent_[static_cast<std::size_t>(a)];
      p = parent_[static_cast<std::size_t>(p)];  // path halving
      a = p;
    }
    return a;
  }
  void Union(int a, int b) {
    a = Find(a);
    b = Find(b);
    if (a == b) return;
    if (a < b) {
      parent_[static_cast<std::size_t>(b)] = a;
    } else {
      parent_[static_cast<std::size_t>(a)] = b;
    }
  }

 private:
  std::vector<int> parent_;
};

/// Labels the 8-connected components of the pixels for which active(i) holds (i = row * cols +
/// col), two neighbouring active pixels joining when joins(i, j) holds. Returns per-pixel labels
/// (-1 for inactive pixels, else 0..n-1 in raster order of each component's first pixel) and
/// sets *n_components.
template <typename Active, typename Joins>
std::vector<int> LabelComponents8(int rows, int cols, Active&& active, Joins&& joins,
                                  int* n_components) {
  const int n = rows * cols;
  DisjointSets sets(n);
  std::vector<char> on(static_cast<std::size_t>(n), 0);
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) {
      const int i = r * cols + c;
      if (!active(i)) continue;
      on[static_cast<std::size_t>(i)] = 1;
      // Already visited neighbours: W, NW, N, NE.
      if (c > 0 && on[static_cast<std::size_t>(i - 1)] && joins(i, i - 1)) sets.Union(i, i - 1);
      if (r > 0) {
        const int up = i - cols;
        if (c > 0 && on[static_cast<std::size_t>(up - 1)] && joins(i, up - 1))
          sets.Union(i, up - 1);
        if (on[static_cast<std::size_t>(up)] && joins(i, up)) sets.Union(i, up);
        if (c + 1 < cols && on[static_cast<std::size_t>(up + 1)] && joins(i, up + 1))
          sets.Union(i, up + 1);
      }
    }
  }
  std::vector<int> labels(static_cast<std::size_t>(n), -1);
  std::vector<int> root_label(static_cast<std::size_t>(n), -1);
  int next = 0;
  for (int i = 0; i < n; ++i) {
    if (!on[static_cast<std::size_t>(i)]) continue;
    const int root = sets.Find(i);
    int& l = root_label[static_cast<std::size_t>(root)];
    if (l < 0) l = next++;
    labels[static_cast<std::size_t>(i)] = l;
  }
  *n_components = next;
  return labels;
}

}  // namespace armeye::detail
