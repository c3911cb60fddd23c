#include "armeye/perception/maxflow_grid.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

namespace armeye {
namespace {

template <typename Cap>
bool BadCap(Cap c) {
  if constexpr (std::is_integral_v<Cap>) {
    return c < 0;
  } else {
    return !(c >= 0) || !std::isfinite(c);
  }
}

// !BadCap(c), as a comparison without branches (NaN fails both).
template <typename Cap>
bool GoodCap(Cap c) {
  if constexpr (std::is_integral_v<Cap>) {
    return c >= 0;
  } else {
    return (c >= Cap(0)) & (c <= std::numeric_limits<Cap>::max());
  }
}

template <typename Cap>
bool InGrid(int x, int y, int k, int w, int h) {
  const int nx = x + kGridDx[k];
  const int ny = y + kGridDy[k];
  return nx >= 0 && ny >= 0 && nx < w && ny < h;
}

}  // namespace

template <typename Cap>
GridGraph8<Cap>::GridGraph8(int w, int h)
    : width(w),
      height(h),
      source_cap(static_cast<std::size_t>(std::max(0, w * h)), Cap(0)),
      sink_cap(static_cast<std::size_t>(std::max(0, w * h)), Cap(0)),
      arc_cap(static_cast<std::size_t>(std::max(0, w * h)) * 8, Cap(0)) {}

template <typename Cap>
bool GridGraph8<Cap>::IsValid(std::string* error) const {
  auto fail = [&](const std::string& m) {
    if (error) *error = m;
    return false;
  };
  if (width <= 0 || height <= 0) return fail("grid graph: size must be positive");
  const std::size_t n = static_cast<std::size_t>(width) * static_cast<std::size_t>(height);
  if (source_cap.size() != n || sink_cap.size() != n || arc_cap.size() != n * 8) {
    return fail("grid graph: capacity arrays do not match " + std::to_string(width) + "x" +
                std::to_string(height));
  }
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      const std::size_t i = static_cast<std::size_t>(y) * width + x;
      if (BadCap(source_cap[i]) || BadCap(sink_cap[i])) {
        std::ostringstream s;
        s << "grid graph: terminal capacity of pixel (" << x << ", " << y
          << ") is negative or not finite";
        return fail(s.str());
      }
      for (int k = 0; k < 8; ++k) {
        const Cap c = arc_cap[i * 8 + k];
        if (BadCap(c)) {
          std::ostringstream s;
          s << "grid graph: arc " << k << " of pixel (" << x << ", " << y
            << ") is negative or not finite";
          return fail(s.str());
        }
        if (c != Cap(0) && !InGrid<Cap>(x, y, k, width, height)) {
          std::ostringstream s;
          s << "grid graph: arc " << k << " of pixel (" << x << ", " << y
            << ") leaves the grid with non-zero capacity";
          return fail(s.str());
        }
      }
    }
  }
  return true;
}

template <typename Cap>
double GridGraph8<Cap>::CutCost(const std::vector<std::uint8_t>& source_side) const {
  using Acc = std::conditional_t<std::is_integral_v<Cap>, std::int64_t, double>;
  Acc cost = 0;
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      const std::size_t i = static_cast<std::size_t>(y) * width + x;
      if (source_side[i]) {
        cost += sink_cap[i];
        for (int k = 0; k < 8; ++k) {
          if (!InGrid<Cap>(x, y, k, width, height)) continue;
          const std::size_t j = i + static_cast<std::size_t>(kGridDy[k] * width + kGridDx[k]);
          if (!source_side[j]) cost += arc_cap[i * 8 + k];
        }
      } else {
        cost += source_cap[i];
      }
    }
  }
  return static_cast<double>(cost);
}

template <typename Cap>
void GridMaxFlow<Cap>::SetTerminal(std::int32_t i, Cap tr) {
  Node& nd = nodes_[static_cast<std::size_t>(i)];
  nd = Node{tr, 0, 0, kFree, 0, 0};
  if (tr != Cap(0)) {
    nd.parent = kTerminal;
    nd.sink = tr < Cap(0);
    nd.dist = 1;
    SetActive(i);
  }
}

template <typename Cap>
void GridMaxFlow<Cap>::ResetTrees() {
  orphans_.clear();
  orphan_head_ = 0;
  queue_.clear();
  queue_next_.clear();
  queue_head_ = 0;
  time_ = 0;
  stats_ = {};
}

template <typename Cap>
void GridMaxFlow<Cap>::SetActive(std::int32_t i) {
  Node& n = nodes_[static_cast<std::size_t>(i)];
  if (n.active) return;
  n.active = 1;
  queue_next_.push_back(i);
}

template <typename Cap>
std::int32_t GridMaxFlow<Cap>::NextActive() {
  for (;;) {
    if (queue_head_ == queue_.size()) {
      if (queue_next_.empty()) return -1;
      queue_.swap(queue_next_);
      queue_next_.clear();
      queue_head_ = 0;
    }
    const std::int32_t i = queue_[queue_head_++];
    Node& n = nodes_[static_cast<std::size_t>(i)];
    n.active = 0;
    if (n.parent != kFree) return i;
  }
}

template <typename Cap>
void GridMaxFlow<Cap>::FixDominant(int w, int h) {
  // A pixel i is fixed to the source when its source margin tr_i - out_i > 0 (out_i: its arcs
  // out), to the sink when its sink margin -tr_i - in_i > 0. Folding a fixed neighbour's arcs
  // (below) raises a pixel's margin on the neighbour's side by r_ij + r_ji and leaves the other
  // margin unchanged, so the fixed set is the closure of that rule and does not depend on the
  // order; it is found on the margins alone, before anything is folded:
  // 1. one raster pass fixes the pixels dominant on their own (Node::fixed 1 / 2; most of a
  //    segmentation graph: its seeds and strong unaries) and counts the arcs between two of
  //    them on opposite sides (paid in every cut) into the flow value;
  // 2. a second pass visits the free pixels only: each adds what its fixed neighbours of step 1
  //    give its margins and may be fixed (Node::fixed 3 / 4); a pixel fixed here gives to its
  //    free neighbours at once, and one behind the pass whose margin turns positive is fixed
  //    then (those ahead are checked when the pass reaches them);
  // 3. the arcs between fixed and free pixels are folded into the free pixels' terminals.
  Cap* rc = rc_.data();
  Node* nd = nodes_.data();
  std::vector<Cap>& m_src = scratch_s_;
  std::vector<Cap>& m_snk = scratch_t_;
  m_src.resize(nodes_.size());
  m_snk.resize(nodes_.size());
  Flow flow = 0;
  // i pays its own terminal toward the other side in every cut: tr = a - b keeps min(a, b) in
  // the flow already, the rest is added (its tr then only names its side).
  auto settle = [&](std::int32_t i, int side) {
    const Cap tr = nd[i].tr;
    flow += static_cast<Flow>(side == 1 ? std::max(static_cast<Cap>(-tr), Cap(0))
                                        : std::max(tr, Cap(0)));
    nd[i].tr = side == 1 ? Cap(1) : Cap(-1);
  };
  // The arc between fixed i (side) and fixed j on the other side, paid in every cut.
  auto opposite_arc = [&](std::int32_t i, int k, int side) {
    const std::int32_t j = i + off_[k];
    return side == 1 ? rc[static_cast<std::size_t>(i) * 8 + k]
                     : rc[static_cast<std::size_t>(j) * 8 + (7 - k)];
  };
  auto side_of = [](std::uint8_t f) { return ((f - 1) & 1) + 1; };
  for (int y = 0; y < h; ++y) {
    const std::int32_t row_p = (y + 1) * wp_ + 1;
    for (std::int32_t p = row_p; p < row_p + w; ++p) {
      const Cap* r = rc + static_cast<std::size_t>(p) * 8;
      const Cap out = ((r[0] + r[4]) + (r[1] + r[5])) + ((r[2] + r[6]) + (r[3] + r[7]));
      Cap in = 0;
      for (int k = 0; k < 8; ++k) in += rc[static_cast<std::size_t>(p + off_[k]) * 8 + (7 - k)];
      const Cap tr = nd[p].tr;
      const Cap ms = tr - out, mt = -tr - in;
      int side = 0;
      if (ms > Cap(0)) {
        side = 1;
      } else if (mt > Cap(0)) {
        side = 2;
      } else {
        m_src[static_cast<std::size_t>(p)] = ms;
        m_snk[static_cast<std::size_t>(p)] = mt;
        continue;
      }
      settle(p, side);
      nd[p].fixed = static_cast<std::uint8_t>(side);
      for (int k = 0; k < 4; ++k) {  // the neighbours behind: each pair once
        if (nd[p + off_[k]].fixed == 3 - side) flow += static_cast<Flow>(opposite_arc(p, k, side));
      }
    }
  }
  std::vector<std::int32_t>& stack = orphans_;  // empty here; Run clears it again
  std::int32_t cursor = 0;
  auto fix_late = [&](std::int32_t i, int side) {
    settle(i, side);
    nd[i].fixed = static_cast<std::uint8_t>(side + 2);
    Cap* m = side == 1 ? m_src.data() : m_snk.data();
    for (int k = 0; k < 8; ++k) {
      const std::int32_t j = i + off_[k];
      const std::uint8_t fj = nd[j].fixed;
      if (fj != 0) {
        if (side_of(fj) != side) flow += static_cast<Flow>(opposite_arc(i, k, side));
        continue;
      }
      if (j >= cursor) {
        // Not visited yet: what i gives is added now, the rest at the visit.
        m[j] +=
            rc[static_cast<std::size_t>(i) * 8 + k] + rc[static_cast<std::size_t>(j) * 8 + (7 - k)];
        continue;
      }
      Cap& mj = m[j];
      const bool was = mj > Cap(0);
      mj += rc[static_cast<std::size_t>(i) * 8 + k] + rc[static_cast<std::size_t>(j) * 8 + (7 - k)];
      if (!was && mj > Cap(0)) stack.push_back(j);
    }
  };
  auto check = [&](std::int32_t j) {
    if (m_src[static_cast<std::size_t>(j)] > Cap(0)) {
      fix_late(j, 1);
    } else if (m_snk[static_cast<std::size_t>(j)] > Cap(0)) {
      fix_late(j, 2);
    }
  };
  for (int y = 0; y < h; ++y) {
    const std::int32_t row_p = (y + 1) * wp_ + 1;
    for (std::int32_t p = row_p; p < row_p + w; ++p) {
      if (nd[p].fixed) continue;
      cursor = p;
      Cap gs = 0, gt = 0;
      for (int k = 0; k < 8; ++k) {
        const std::int32_t j = p + off_[k];
        const std::uint8_t fj = nd[j].fixed;
        if (fj == 0 || fj > 2) continue;
        const Cap c =
            rc[static_cast<std::size_t>(p) * 8 + k] + rc[static_cast<std::size_t>(j) * 8 + (7 - k)];
        if (fj == 1) {
          gs += c;
        } else {
          gt += c;
        }
      }
      m_src[static_cast<std::size_t>(p)] += gs;
      m_snk[static_cast<std::size_t>(p)] += gt;
      cursor = p + 1;  // p itself is visited now
      check(p);
      while (!stack.empty()) {
        const std::int32_t j = stack.back();
        stack.pop_back();
        if (!nd[j].fixed) check(j);
      }
    }
  }
  // 3. Fold: a free pixel j with a source-fixed neighbour i gains the source capacity r_ij (the
  // arc is paid exactly when j is on the sink side), with a sink-fixed one the sink capacity
  // r_ji; both arcs between them are removed. Terminal capacities a (source) and b (sink) are
  // kept as tr = a - b with min(a, b) in the flow value.
  for (int y = 0; y < h; ++y) {
    const std::int32_t row_p = (y + 1) * wp_ + 1;
    for (std::int32_t j = row_p; j < row_p + w; ++j) {
      if (nd[j].fixed) continue;
      Cap* r = rc + static_cast<std::size_t>(j) * 8;
      Cap tj = nd[j].tr;
      for (int k = 0; k < 8; ++k) {
        const std::int32_t i = j + off_[k];
        const std::uint8_t fi = nd[i].fixed;
        if (fi == 0) continue;
        Cap& to_j = rc[static_cast<std::size_t>(i) * 8 + (7 - k)];
        if (side_of(fi) == 1) {
          flow += static_cast<Flow>(std::min(to_j, std::max(static_cast<Cap>(-tj), Cap(0))));
          tj += to_j;
        } else {
          flow += static_cast<Flow>(std::min(r[k], std::max(tj, Cap(0))));
          tj -= r[k];
        }
        to_j = 0;
        r[k] = 0;
      }
      nd[j].tr = tj;
    }
  }
  flow_ += flow;
}

template <typename Cap>
void GridMaxFlow<Cap>::Init(const GridGraph8<Cap>& g) {
  const int w = g.width;
  const int h = g.height;
  const std::size_t n_in = static_cast<std::size_t>(w) * static_cast<std::size_t>(h);
  if (w <= 0 || h <= 0 || g.source_cap.size() != n_in || g.sink_cap.size() != n_in ||
      g.arc_cap.size() != n_in * 8) {
    std::string e;
    g.IsValid(&e);
    throw std::invalid_argument(e);
  }
  wp_ = w + 2;
  hp_ = h + 2;
  for (int k = 0; k < 8; ++k) off_[k] = kGridDy[k] * wp_ + kGridDx[k];
  const std::size_t n = static_cast<std::size_t>(wp_) * static_cast<std::size_t>(hp_);
  rc_.resize(n * 8);
  nodes_.resize(n);
  queue_.reserve(n);
  queue_next_.reserve(n);
  ResetTrees();
  flow_ = 0;
  const Node free_node{Cap(0), 0, 0, kFree, 0, 0};
  // Padding: one ring of nodes with no capacity, never in a tree. Every entry is written once.
  auto clear_node = [&](std::size_t p) {
    nodes_[p] = free_node;
    std::fill_n(&rc_[p * 8], 8, Cap(0));
  };
  for (int x = 0; x < wp_; ++x) {
    clear_node(static_cast<std::size_t>(x));
    clear_node(static_cast<std::size_t>(hp_ - 1) * wp_ + x);
  }
  // Validity (BadCap) is accumulated without branches so that the copy loops vectorise.
  bool ok = true;
  for (int y = 0; y < h; ++y) {
    clear_node(static_cast<std::size_t>(y + 1) * wp_);
    clear_node(static_cast<std::size_t>(y + 1) * wp_ + wp_ - 1);
    const std::size_t row_in = static_cast<std::size_t>(y) * w;
    const std::int32_t row_p = (y + 1) * wp_ + 1;
    const Cap* src = &g.arc_cap[row_in * 8];
    Cap* dst = &rc_[static_cast<std::size_t>(row_p) * 8];
    const std::size_t n_row = static_cast<std::size_t>(w) * 8;
    std::int32_t row_ok = 1;  // an int, not a bool, so that the reduction vectorises
    for (std::size_t j = 0; j < n_row; ++j) {
      const Cap c = src[j];
      dst[j] = c;
      row_ok &= static_cast<std::int32_t>(GoodCap(c));
    }
    // Arcs leaving the grid: only pixels on the border have them.
    for (int x = 0; x < w; ++x) {
      if (x == 1 && y != 0 && y != h - 1) x = std::max(1, w - 1);
      const Cap* a = &src[static_cast<std::size_t>(x) * 8];
      for (int k = 0; k < 8; ++k) {
        if (a[k] != Cap(0) && !InGrid<Cap>(x, y, k, w, h)) ok = false;
      }
    }
    const Cap* cs = &g.source_cap[row_in];
    const Cap* ct = &g.sink_cap[row_in];
    Node* nd = &nodes_[static_cast<std::size_t>(row_p)];
    for (int x = 0; x < w; ++x) {
      row_ok &= static_cast<std::int32_t>(GoodCap(cs[x]));
      row_ok &= static_cast<std::int32_t>(GoodCap(ct[x]));
      flow_ += static_cast<Flow>(std::min(cs[x], ct[x]));
      nd[x].tr = cs[x] - ct[x];
    }
    ok &= row_ok != 0;
  }
  const bool bad = !ok;
  if (bad) {
    std::string e;
    g.IsValid(&e);
    throw std::invalid_argument(e);
  }
}

template <typename Cap>
void GridMaxFlow<Cap>::StartTrees() {
  const int w = wp_ - 2, h = hp_ - 2;
  PushDirect(w, h);
  for (int y = 0; y < h; ++y) {
    const std::int32_t row_p = (y + 1) * wp_ + 1;
    for (std::int32_t p = row_p; p < row_p + w; ++p) {
      Node& nd = nodes_[static_cast<std::size_t>(p)];
      if (nd.fixed) {
        ++stats_.fixed;
        // Its arcs to free pixels were folded away: a root that never grows, not made active.
        nd = Node{nd.tr, 0, 1, kTerminal, static_cast<std::uint8_t>(nd.tr < Cap(0)), 0, 0};
      } else {
        SetTerminal(p, nd.tr);
      }
    }
  }
}

template <typename Cap>
void GridMaxFlow<Cap>::PushDirect(int w, int h) {
  Cap* rc = rc_.data();
  Node* nd = nodes_.data();
  for (int y = 0; y < h; ++y) {
    const std::int32_t row_p = (y + 1) * wp_ + 1;
    for (std::int32_t p = row_p; p < row_p + w; ++p) {
      Cap tp = nd[p].tr;
      if (!(tp > Cap(0)) || nd[p].fixed) continue;  // a fixed pixel has no arcs left
      Cap* r = rc + static_cast<std::size_t>(p) * 8;
      for (int k = 0; k < 8; ++k) {
        const std::int32_t q = p + off_[k];
        const Cap tq = nd[q].tr;
        if (!(tq < Cap(0)) || !(r[k] > Cap(0))) continue;
        const Cap b = std::min(std::min(tp, r[k]), static_cast<Cap>(-tq));
        r[k] -= b;
        rc[static_cast<std::size_t>(q) * 8 + (7 - k)] += b;
        tp -= b;
        nd[q].tr = tq + b;
        flow_ += static_cast<Flow>(b);
        ++stats_.augmentations;
        if (!(tp > Cap(0))) break;
      }
      nd[p].tr = tp;
    }
  }
}

template <typename Cap>
void GridMaxFlow<Cap>::Augment(std::int32_t s_node, std::int32_t t_node, int k) {
  ++stats_.augmentations;
  Cap* rc = rc_.data();
  Node* nd = nodes_.data();
  Cap b = rc[s_node * 8 + k];
  std::int32_t i = s_node;
  for (;;) {
    const std::uint8_t p = nd[i].parent;
    if (p == kTerminal) break;
    const std::int32_t j = i + off_[p];
    b = std::min(b, rc[j * 8 + (7 - p)]);
    i = j;
    ++stats_.path_arcs;
  }
  b = std::min(b, nd[i].tr);
  stats_.path_arcs += 3;
  i = t_node;
  for (;;) {
    const std::uint8_t p = nd[i].parent;
    if (p == kTerminal) break;
    b = std::min(b, rc[i * 8 + p]);
    i = i + off_[p];
    ++stats_.path_arcs;
  }
  b = std::min(b, static_cast<Cap>(-nd[i].tr));

  rc[s_node * 8 + k] -= b;
  rc[t_node * 8 + (7 - k)] += b;
  i = s_node;
  for (;;) {
    const std::uint8_t p = nd[i].parent;
    if (p == kTerminal) break;
    const std::int32_t j = i + off_[p];
    Cap& fwd = rc[j * 8 + (7 - p)];
    fwd -= b;
    rc[i * 8 + p] += b;
    if (fwd == Cap(0)) {
      nd[i].parent = kOrphan;
      orphans_.push_back(i);
    }
    i = j;
  }
  nd[i].tr -= b;
  if (nd[i].tr == Cap(0)) {
    nd[i].parent = kOrphan;
    orphans_.push_back(i);
  }
  i = t_node;
  for (;;) {
    const std::uint8_t p = nd[i].parent;
    if (p == kTerminal) break;
    const std::int32_t j = i + off_[p];
    Cap& fwd = rc[i * 8 + p];
    fwd -= b;
    rc[j * 8 + (7 - p)] += b;
    if (fwd == Cap(0)) {
      nd[i].parent = kOrphan;
      orphans_.push_back(i);
    }
    i = j;
  }
  nd[i].tr += b;
  if (nd[i].tr == Cap(0)) {
    nd[i].parent = kOrphan;
    orphans_.push_back(i);
  }
  flow_ += static_cast<Flow>(b);
}

template <typename Cap>
void GridMaxFlow<Cap>::AdoptSource(std::int32_t i) {
  constexpr std::int32_t kInf = std::numeric_limits<std::int32_t>::max();
  Cap* rc = rc_.data();
  Node* nd = nodes_.data();
  std::int32_t d_min = kInf;
  int k_min = -1;
  for (int k = 0; k < 8; ++k) {
    const std::int32_t j = i + off_[k];
    if (!(rc[j * 8 + (7 - k)] > Cap(0))) continue;  // arc j -> i
    if (nd[j].sink || nd[j].parent == kFree) continue;
    std::int32_t d = 0;
    std::int32_t x = j;
    for (;;) {
      if (nd[x].ts == time_) {
        d += nd[x].dist;
        break;
      }
      const std::uint8_t p = nd[x].parent;
      ++d;
      ++stats_.adopt_steps;
      if (p == kTerminal) {
        nd[x].ts = time_;
        nd[x].dist = 1;
        break;
      }
      if (p == kOrphan) {
        d = kInf;
        break;
      }
      x += off_[p];
    }
    if (d == kInf) continue;
    if (d < d_min) {
      k_min = k;
      d_min = d;
    }
    for (x = j; nd[x].ts != time_; x += off_[nd[x].parent]) {
      nd[x].ts = time_;
      nd[x].dist = d--;
    }
  }
  if (k_min >= 0) {
    nd[i].parent = static_cast<std::uint8_t>(k_min);
    nd[i].ts = time_;
    nd[i].dist = d_min + 1;
    return;
  }
  nd[i].parent = kFree;
  for (int k = 0; k < 8; ++k) {
    const std::int32_t j = i + off_[k];
    if (nd[j].sink || nd[j].parent == kFree) continue;
    if (rc[j * 8 + (7 - k)] > Cap(0)) SetActive(j);
    if (nd[j].parent == 7 - k) {
      nd[j].parent = kOrphan;
      orphans_.push_back(j);
    }
  }
}

template <typename Cap>
void GridMaxFlow<Cap>::AdoptSink(std::int32_t i) {
  constexpr std::int32_t kInf = std::numeric_limits<std::int32_t>::max();
  Cap* rc = rc_.data();
  Node* nd = nodes_.data();
  std::int32_t d_min = kInf;
  int k_min = -1;
  for (int k = 0; k < 8; ++k) {
    const std::int32_t j = i + off_[k];
    if (!(rc[i * 8 + k] > Cap(0))) continue;  // arc i -> j
    if (!nd[j].sink || nd[j].parent == kFree) continue;
    std::int32_t d = 0;
    std::int32_t x = j;
    for (;;) {
      if (nd[x].ts == time_) {
        d += nd[x].dist;
        break;
      }
      const std::uint8_t p = nd[x].parent;
      ++d;
      ++stats_.adopt_steps;
      if (p == kTerminal) {
        nd[x].ts = time_;
        nd[x].dist = 1;
        break;
      }
      if (p == kOrphan) {
        d = kInf;
        break;
      }
      x += off_[p];
    }
    if (d == kInf) continue;
    if (d < d_min) {
      k_min = k;
      d_min = d;
    }
    for (x = j; nd[x].ts != time_; x += off_[nd[x].parent]) {
      nd[x].ts = time_;
      nd[x].dist = d--;
    }
  }
  if (k_min >= 0) {
    nd[i].parent = static_cast<std::uint8_t>(k_min);
    nd[i].ts = time_;
    nd[i].dist = d_min + 1;
    return;
  }
  nd[i].parent = kFree;
  for (int k = 0; k < 8; ++k) {
    const std::int32_t j = i + off_[k];
    if (!nd[j].sink || nd[j].parent == kFree) continue;
    if (rc[i * 8 + k] > Cap(0)) SetActive(j);
    if (nd[j].parent == 7 - k) {
      nd[j].parent = kOrphan;
      orphans_.push_back(j);
    }
  }
}

template <typename Cap>
typename GridMaxFlow<Cap>::Flow GridMaxFlow<Cap>::Solve(const GridGraph8<Cap>& graph) {
  has_prev_ = false;  // only Resolve keeps the capacities (a copy of the graph)
  Init(graph);
  FixDominant(graph.width, graph.height);
  StartTrees();
  return Run();
}

template <typename Cap>
typename GridMaxFlow<Cap>::Flow GridMaxFlow<Cap>::Resolve(const GridGraph8<Cap>& graph) {
  if (!has_prev_ || graph.width != prev_.width || graph.height != prev_.height) {
    has_prev_ = false;  // Init may throw half-way
    Init(graph);
    StartTrees();
    prev_ = graph;
    has_prev_ = true;
    return Run();
  }
  const std::size_t n_cap = static_cast<std::size_t>(graph.width) * graph.height;
  if (graph.source_cap.size() != n_cap || graph.sink_cap.size() != n_cap ||
      graph.arc_cap.size() != n_cap * 8) {
    std::string e;
    graph.IsValid(&e);
    throw std::invalid_argument(e);
  }
  bool bad = false;  // checked on the way (IsValid names the problem)
  // The residual graph R of the last flow F satisfies E_old(x) = F + E_R(x) for every cut x, so
  // E_new(x) = F + E_R(x) + (E_new - E_old)(x): the capacity changes are added to R. A residual
  // arc that would turn negative (the new capacity is below the flow it carries) is rewritten
  // with a [x_i = S, x_j = T] = a [x_i = S] - a [x_j = S] + a [x_j = S, x_i = T]: the reverse
  // arc absorbs it (r_ij + r_ji = c_ij + c_ji >= 0 stays) and the two terminal terms go to the
  // nodes (Kohli and Torr 2005). Terminal terms are folded as A [x = T] + B [x = S] =
  // min(A, B) + residual, the min(A, B) into the flow value.
  const int w = graph.width, h = graph.height;
  const std::size_t n_in = static_cast<std::size_t>(w) * static_cast<std::size_t>(h);
  std::vector<Cap>& add_s = scratch_s_;  // added cost of the pixel ending on the sink side
  std::vector<Cap>& add_t = scratch_t_;  // added cost of the pixel ending on the source side
  add_s.resize(n_in);
  add_t.resize(n_in);
  for (std::size_t i = 0; i < n_in; ++i) {
    bad |= BadCap(graph.source_cap[i]) || BadCap(graph.sink_cap[i]);
    add_s[i] = graph.source_cap[i] - prev_.source_cap[i];
    add_t[i] = graph.sink_cap[i] - prev_.sink_cap[i];
  }
  for (const Cap c : graph.arc_cap) bad |= BadCap(c);
  Cap* rc = rc_.data();
  for (int y = 0; y < h; ++y) {
    const bool edge_row = y == 0 || y == h - 1;
    for (int x = 0; x < w; ++x) {
      const std::size_t i = static_cast<std::size_t>(y) * w + x;
      const std::size_t p = static_cast<std::size_t>(y + 1) * wp_ + x + 1;
      if (edge_row || x == 0 || x == w - 1) {
        for (int k = 0; k < 8; ++k) {
          if (graph.arc_cap[i * 8 + k] != Cap(0) && !InGrid<Cap>(x, y, k, w, h)) bad = true;
        }
      }
      if (bad) continue;
      for (int k = 4; k < 8; ++k) {  // each undirected neighbour pair once
        if (!InGrid<Cap>(x, y, k, w, h)) continue;
        const std::size_t j = i + static_cast<std::size_t>(kGridDy[k] * w + kGridDx[k]);
        const std::size_t q = p + static_cast<std::size_t>(off_[k]);
        Cap& r_ij = rc[p * 8 + k];
        Cap& r_ji = rc[q * 8 + (7 - k)];
        r_ij += graph.arc_cap[i * 8 + k] - prev_.arc_cap[i * 8 + k];
        r_ji += graph.arc_cap[j * 8 + (7 - k)] - prev_.arc_cap[j * 8 + (7 - k)];
        if (r_ij < Cap(0)) {
          add_t[i] += r_ij;
          add_t[j] -= r_ij;
          r_ji = std::max(Cap(0), static_cast<Cap>(r_ji + r_ij));
          r_ij = Cap(0);
        } else if (r_ji < Cap(0)) {
          add_t[j] += r_ji;
          add_t[i] -= r_ji;
          r_ij = std::max(Cap(0), static_cast<Cap>(r_ij + r_ji));
          r_ji = Cap(0);
        }
      }
    }
  }
  if (bad) {
    // The residual graph was changed in part: the next Resolve starts from scratch.
    has_prev_ = false;
    std::string e;
    graph.IsValid(&e);
    throw std::invalid_argument(e);
  }
  // Fresh search trees over the updated residual graph.
  ResetTrees();
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const std::size_t i = static_cast<std::size_t>(y) * w + x;
      const std::int32_t p = (y + 1) * wp_ + x + 1;
      const Cap tr = nodes_[static_cast<std::size_t>(p)].tr;
      const Cap a = std::max(tr, Cap(0)) + add_s[i];
      const Cap b = std::max(static_cast<Cap>(-tr), Cap(0)) + add_t[i];
      flow_ += static_cast<Flow>(std::min(a, b));
      nodes_[static_cast<std::size_t>(p)].tr = a - b;
    }
  }
  StartTrees();
  prev_ = graph;
  return Run();
}

template <typename Cap>
typename GridMaxFlow<Cap>::Flow GridMaxFlow<Cap>::Run() {
  Cap* rc = rc_.data();
  Node* nd = nodes_.data();
  std::int32_t current = -1;
  for (;;) {
    std::int32_t i = current;
    if (i >= 0) {
      nd[i].active = 0;
      if (nd[i].parent == kFree) i = -1;
    }
    if (i < 0) {
      i = NextActive();
      if (i < 0) break;
    }
    ++stats_.growth_steps;
    Node& n = nd[i];
    int found = -1;
    if (!n.sink) {
      const Cap* r = rc + static_cast<std::size_t>(i) * 8;
      for (int k = 0; k < 8; ++k) {
        if (!(r[k] > Cap(0))) continue;
        const std::int32_t j = i + off_[k];
        Node& m = nd[j];
        if (m.parent == kFree) {
          m.sink = 0;
          m.parent = static_cast<std::uint8_t>(7 - k);
          m.ts = n.ts;
          m.dist = n.dist + 1;
          SetActive(j);
        } else if (m.sink) {
          found = k;
          break;
        } else if (m.ts <= n.ts && m.dist > n.dist) {
          m.parent = static_cast<std::uint8_t>(7 - k);
          m.ts = n.ts;
          m.dist = n.dist + 1;
        }
      }
    } else {
      for (int k = 0; k < 8; ++k) {
        const std::int32_t j = i + off_[k];
        if (!(rc[static_cast<std::size_t>(j) * 8 + (7 - k)] > Cap(0))) continue;
        Node& m = nd[j];
        if (m.parent == kFree) {
          m.sink = 1;
          m.parent = static_cast<std::uint8_t>(7 - k);
          m.ts = n.ts;
          m.dist = n.dist + 1;
          SetActive(j);
        } else if (!m.sink) {
          found = k;
          break;
        } else if (m.ts <= n.ts && m.dist > n.dist) {
          m.parent = static_cast<std::uint8_t>(7 - k);
          m.ts = n.ts;
          m.dist = n.dist + 1;
        }
      }
    }
    ++time_;
    if (found < 0) {
      current = -1;
      continue;
    }
    n.active = 1;  // keep i marked active while it is being reprocessed
    current = i;
    if (!n.sink) {
      Augment(i, i + off_[found], found);
    } else {
      Augment(i + off_[found], i, 7 - found);
    }
    while (orphan_head_ < orphans_.size()) {
      const std::int32_t o = orphans_[orphan_head_++];
      ++stats_.orphans;
      if (nd[o].sink) {
        AdoptSink(o);
      } else {
        AdoptSource(o);
      }
    }
    orphans_.clear();
    orphan_head_ = 0;
  }
  const int w = wp_ - 2;
  const int h = hp_ - 2;
  source_side_.assign(static_cast<std::size_t>(w) * static_cast<std::size_t>(h), 0);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const Node& q = nd[(y + 1) * wp_ + x + 1];
      source_side_[static_cast<std::size_t>(y) * w + x] = q.parent != kFree && !q.sink;
    }
  }
  return flow_;
}

template struct GridGraph8<float>;
template struct GridGraph8<double>;
template struct GridGraph8<std::int32_t>;
template class GridMaxFlow<float>;
template class GridMaxFlow<double>;
template class GridMaxFlow<std::int32_t>;

}  // namespace armeye
