// Exact s-t max-flow / min-cut on 8-connected image grids (the inference step of thesis 3.2.3).
//
// The segmentation energies of chapter 3 live on the pixel grid with an 8-neighbourhood, so the
// graph has a fixed, implicit topology. GridMaxFlow is Boykov-Kolmogorov's augmenting-path
// algorithm (search trees grown from both terminals, reused after each augmentation, orphans
// adopted with the timestamp/distance heuristic) specialised for that topology: no arc or node
// pointers, a neighbour is an index offset on a grid padded by one pixel of zero capacity, the
// residual capacities of one node's eight arcs share a 32-byte block, and node state is 16
// bytes (float and int32 capacities). Written from the published algorithm (Boykov and Kolmogorov,
// PAMI 2004); no GPL code. Before the search, Solve fixes the pixels whose terminal outweighs
// all their arcs toward the other terminal (seeds, strong unaries: most of a segmentation graph)
// and folds their arcs into their free neighbours' terminals, which keeps the cut function.
//
// Inputs: a GridGraph8 (terminal capacities per pixel, eight directed arc capacities per pixel).
// Output: the max-flow value (= min-cut cost) and the minimal source side of a minimum cut (the
// pixels reachable from the source in the final residual graph).
#pragma once

#include <cstdint>
#include <string>
#include <type_traits>
#include <vector>

namespace armeye {

/// Neighbour directions of the 8-connected grid, k = 0..7, as (dx, dy) pixel offsets:
/// (-1,-1) (0,-1) (1,-1) (-1,0) (1,0) (-1,1) (0,1) (1,1). The reverse of direction k is 7 - k.
inline constexpr int kGridDx[8] = {-1, 0, 1, -1, 1, -1, 0, 1};
inline constexpr int kGridDy[8] = {-1, -1, -1, 0, 0, 1, 1, 1};
inline constexpr int GridReverse(int k) {
  return 7 - k;
}

/// Capacities of an 8-connected grid graph of width x height pixels, row-major (i = y * width + x).
/// Cap is float, double or std::int32_t; every capacity must be finite and >= 0.
template <typename Cap>
struct GridGraph8 {
  int width = 0;
  int height = 0;
  std::vector<Cap> source_cap;  ///< [i]: capacity source -> pixel i (cost of labelling i sink)
  std::vector<Cap> sink_cap;    ///< [i]: capacity pixel i -> sink (cost of labelling i source)
  /// [i * 8 + k]: capacity of the arc from pixel i to its neighbour in direction k (paid when i is
  /// on the source side and the neighbour on the sink side). Arcs leaving the grid must be 0.
  std::vector<Cap> arc_cap;

  GridGraph8() = default;
  /// A graph of the given size with every capacity 0.
  GridGraph8(int w, int h);
  /// Adds an undirected edge of capacity c between pixel i and its neighbour in direction k.
  void AddSymmetric(int i, int k, Cap c) {
    arc_cap[static_cast<std::size_t>(i) * 8 + static_cast<std::size_t>(k)] += c;
    const int j = i + kGridDy[k] * width + kGridDx[k];
    arc_cap[static_cast<std::size_t>(j) * 8 + static_cast<std::size_t>(GridReverse(k))] += c;
  }
  /// False with a sentence when sizes disagree, a capacity is negative or not finite, or an arc
  /// leaves the grid with non-zero capacity.
  bool IsValid(std::string* error) const;
  /// Cost of the cut whose source side is the pixels with source_side[i] != 0 (double or int64
  /// accumulation): sum of sink_cap over source pixels, source_cap over sink pixels and arc_cap
  /// of arcs from source to sink pixels.
  double CutCost(const std::vector<std::uint8_t>& source_side) const;
};

/// Statistics of one solve (for benchmarks and diagnostics).
struct GridMaxFlowStats {
  std::int64_t augmentations = 0;
  std::int64_t growth_steps = 0;  ///< active nodes processed
  std::int64_t orphans = 0;       ///< orphan adoptions attempted
  std::int64_t path_arcs = 0;     ///< arcs of all augmenting paths (terminal arcs included)
  std::int64_t adopt_steps = 0;   ///< tree nodes visited by the adoptions' root walks
  std::int64_t fixed = 0;         ///< pixels decided before the search (dominant terminals)
};

/// Solver object; keeps its buffers between solves so repeated cuts of the same size do not
/// allocate. Not thread-safe; use one object per thread.
template <typename Cap>
class GridMaxFlow {
 public:
  using Flow = std::conditional_t<std::is_integral_v<Cap>, std::int64_t, double>;

  /// Computes the maximum flow of `graph` (which must satisfy IsValid; checked, throws
  /// std::invalid_argument otherwise) and returns its value, which equals the minimum cut cost.
  Flow Solve(const GridGraph8<Cap>& graph);

  /// The same result as Solve(graph) (max-flow value and minimal source side, up to the rounding
  /// of Cap), starting from the flow of the previous Resolve instead of zero (dynamic
  /// graph cuts, Kohli and Torr 2005): the capacity changes are applied to the residual graph
  /// and only the difference is augmented, which is fast when the graph changed little. Without
  /// a previous Resolve of the same size it starts from zero flow. Keeps a copy of the
  /// capacities for the next Resolve (Solve does not, and makes the next Resolve start over).
  /// Throws like Solve.
  Flow Resolve(const GridGraph8<Cap>& graph);

  /// After Solve: 1 for pixels on the source side of the minimum cut (reachable from the source
  /// in the residual graph), else 0; row-major, width * height entries.
  const std::vector<std::uint8_t>& SourceSide() const { return source_side_; }
  const GridMaxFlowStats& stats() const { return stats_; }

 private:
  struct Node {
    Cap tr;                  // terminal residual: > 0 to the source, < 0 to the sink
    std::int32_t ts;         // timestamp of the distance estimate
    std::int32_t dist;       // distance to the terminal along tree parents
    std::uint8_t parent;     // 0..7 direction to parent, kTerminal, kOrphan or kFree
    std::uint8_t sink;       // 1 in the sink tree
    std::uint8_t active;     // 1 while in the active queue (or being processed)
    std::uint8_t fixed = 0;  // FixDominant: decided before the search (Solve only)
  };
  static constexpr std::uint8_t kTerminal = 8;
  static constexpr std::uint8_t kOrphan = 9;
  static constexpr std::uint8_t kFree = 10;

  void Init(const GridGraph8<Cap>& graph);
  // Fixes the pixels whose terminal residual exceeds the total residual of their arcs toward
  // the other terminal (a source pixel's arcs out, a sink pixel's arcs in): such a pixel is on
  // that terminal's side in every minimum cut. Its arcs to free pixels are folded into their
  // terminal residuals and removed (an arc i -> j of a fixed source pixel i is paid exactly when
  // j is on the sink side, like a source arc of j; the arcs j -> i are never paid), arcs between
  // two fixed pixels are left (never searched) but for the paid source-to-sink ones, counted in
  // the flow. The cut function is unchanged up to the flow value, so the max-flow value and the
  // minimal source side are those of the original graph. Not a flow operation: Solve only
  // (Resolve needs the residual graph of a flow). Sets Node::fixed (1 / 3 source, 2 / 4 sink).
  void FixDominant(int w, int h);
  // Saturates the paths source -> i -> j -> sink of one arc (node i with terminal residual > 0,
  // neighbour j with terminal residual < 0) in one sweep before the search: a valid
  // augmentation of a feasible flow, so the max-flow value and minimal cut are unchanged;
  // it spares Run one growth step, augmentation and orphan pass per such path.
  void PushDirect(int w, int h);
  // PushDirect, then SetTerminal of every pixel with its terminal residual in Node::tr.
  void StartTrees();
  Flow Run();  // grows, augments and adopts until no augmenting path is left
  void SetActive(std::int32_t i);
  // Node i starts afresh with terminal residual tr: a non-zero one roots it in the source
  // (tr > 0) or sink (tr < 0) tree and makes it active.
  void SetTerminal(std::int32_t i, Cap tr);
  // Empty search trees, orphan list and active queue (the flow is kept).
  void ResetTrees();
  std::int32_t NextActive();
  void Augment(std::int32_t s_node, std::int32_t t_node, int k);
  void AdoptSource(std::int32_t i);
  void AdoptSink(std::int32_t i);

  int wp_ = 0, hp_ = 0;  // padded size
  std::int32_t off_[8] = {};
  std::vector<Cap> rc_;  // residual of arc (node, k) at [node * 8 + k]
  std::vector<Node> nodes_;
  std::vector<std::int32_t> orphans_;
  std::size_t orphan_head_ = 0;
  // Active queue (FIFO) as two lists: queue_ is read from queue_head_ on, new active nodes are
  // appended to queue_next_, which becomes queue_ when queue_ is used up (as libmaxflow's two
  // lists). Each holds a node at most once, so neither outgrows the grid.
  std::vector<std::int32_t> queue_, queue_next_;
  std::size_t queue_head_ = 0;
  std::int32_t time_ = 0;
  Flow flow_ = 0;
  std::vector<std::uint8_t> source_side_;
  GridMaxFlowStats stats_;
  GridGraph8<Cap> prev_;  // the capacities of the last solve (Resolve applies the change)
  bool has_prev_ = false;
  std::vector<Cap> scratch_s_, scratch_t_;
};

extern template struct GridGraph8<float>;
extern template struct GridGraph8<double>;
extern template struct GridGraph8<std::int32_t>;
extern template class GridMaxFlow<float>;
extern template class GridMaxFlow<double>;
extern template class GridMaxFlow<std::int32_t>;

}  // namespace armeye
