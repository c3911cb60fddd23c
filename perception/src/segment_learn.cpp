#include "armeye/perception/segment_learn.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace armeye {
namespace {

constexpr float kLen[4] = {1.0f, 1.41421356f, 1.0f, 1.41421356f};

// A labelling reduced to what its energy needs: the unary sum and the (distance, length) of every
// edge it cuts, so E(omega) = unary + sum exp(-D / nu) / len / T is cheap for any omega.
struct Labelling {
  double unary = 0;
  std::vector<std::pair<float, float>> cut;  // (D, |q_i - q_j|)
  int mislabelled = 0;                       // free pixels differing from the truth
};

Labelling Reduce(const ObjectProblem& p, const cv::Mat& mask, const cv::Mat& truth) {
  Labelling l;
  const int w = mask.cols, h = mask.rows;
  for (int y = 0; y < h; ++y) {
    const std::uint8_t* m = mask.ptr<std::uint8_t>(y);
    const std::uint8_t* t = truth.ptr<std::uint8_t>(y);
    const std::uint8_t* hd = p.hard.ptr<std::uint8_t>(y);
    const cv::Vec4f* d = p.distance.ptr<cv::Vec4f>(y);
    for (int x = 0; x < w; ++x) {
      if (hd[x] == 0) {
        l.unary += m[x] ? p.cost_object.at<float>(y, x) : p.cost_background.at<float>(y, x);
        l.mislabelled += (m[x] != 0) != (t[x] != 0);
      }
      for (int c = 0; c < 4; ++c) {
        const int k = 4 + c;
        const int nx = x + kGridDx[k], ny = y + kGridDy[k];
        if (nx < 0 || ny < 0 || nx >= w || ny >= h) continue;
        if ((m[x] != 0) != (mask.at<std::uint8_t>(ny, nx) != 0))
          l.cut.emplace_back(d[x][c], kLen[c]);
      }
    }
  }
  return l;
}

double EnergyOf(const Labelling& l, double T, double nu) {
  double pair = 0;
  for (const auto& [d, len] : l.cut) pair += std::exp(-d / nu) / len;
  return l.unary + pair / T;
}

}  // namespace

bool LearnOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& m) {
    if (error) *error = "learn: " + m;
    return false;
  };
  if (!(T_min > 0 && T_min < T_max) || !(nu_min > 0 && nu_min < nu_max)) {
    return fail("bounds must satisfy 0 < min < max");
  }
  if (!(T0 >= T_min && T0 <= T_max && nu0 >= nu_min && nu0 <= nu_max)) {
    return fail("start values must lie inside the bounds");
  }
  if (max_rounds < 1) return fail("max_rounds must be >= 1");
  if (!(margin_fraction >= 0 && margin_fraction < 1)) return fail("margin_fraction in [0, 1)");
  if (!(loss_margin >= 0)) return fail("loss_margin must be >= 0");
  if (!(step_log10 > 0 && min_step_log10 > 0 && min_step_log10 <= step_log10)) {
    return fail("steps must satisfy 0 < min_step_log10 <= step_log10");
  }
  return true;
}

LearnResult LearnEnergyParams(const std::vector<LearnSample>& samples, const LearnOptions& o) {
  std::string error;
  if (!o.IsValid(&error)) throw std::invalid_argument(error);
  std::vector<cv::Mat> truths;
  std::vector<Labelling> truth_l;
  std::vector<int> free_px;
  for (const LearnSample& s : samples) {
    if (s.truth.size() != s.problem.roi.size() || s.truth.type() != CV_8U) {
      throw std::invalid_argument("learn: a sample's truth is not CV_8U of its roi size");
    }
    cv::Mat t = s.truth != 0;
    t.setTo(255, s.problem.hard == 1);
    t.setTo(0, s.problem.hard == 2);
    truths.push_back(t);
    truth_l.push_back(Reduce(s.problem, t, t));
    free_px.push_back(std::max(1, cv::countNonZero(s.problem.hard == 0)));
  }
  std::vector<std::vector<Labelling>> theta(samples.size());
  // Margin loss (eq. 3.37 with a Hamming margin), normalised per sample by its free pixels.
  auto objective = [&](double lt, double ln) {
    const double T = std::pow(10.0, lt), nu = std::pow(10.0, ln);
    double loss = 0;
    for (std::size_t s = 0; s < samples.size(); ++s) {
      const double et = EnergyOf(truth_l[s], T, nu);
      for (const Labelling& f : theta[s]) {
        loss += std::max(0.0, et - EnergyOf(f, T, nu) + o.loss_margin * f.mislabelled) / free_px[s];
      }
    }
    return loss;
  };
  LearnResult r;
  double lt = std::log10(o.T0), ln = std::log10(o.nu0);
  GridMaxFlow<float> solver;
  for (int round = 0; round < o.max_rounds; ++round) {
    LearnRound lr;
    const double T = std::pow(10.0, lt), nu = std::pow(10.0, ln);
    double err_sum = 0;
    for (std::size_t s = 0; s < samples.size(); ++s) {
      const cv::Mat cut = CutObject(samples[s].problem, T, nu, &solver);
      Labelling l = Reduce(samples[s].problem, cut, truths[s]);
      const double err = static_cast<double>(l.mislabelled) / free_px[s];
      err_sum += err;
      if (err > o.margin_fraction) {
        ++lr.wrong;
        theta[s].push_back(std::move(l));
      }
    }
    lr.mean_error = samples.empty() ? 0 : err_sum / samples.size();
    for (const auto& t : theta) lr.constraints += static_cast<int>(t.size());
    lr.T = T;
    lr.nu = nu;
    if (lr.wrong == 0) {
      lr.objective = objective(lt, ln);
      r.rounds.push_back(lr);
      r.converged = true;
      break;
    }
    // Compass pattern search on (log10 T, log10 nu) inside the bounds.
    double best = objective(lt, ln), step = o.step_log10;
    const double lt0 = lt, ln0 = ln;
    const double bounds[4] = {std::log10(o.T_min), std::log10(o.T_max), std::log10(o.nu_min),
                              std::log10(o.nu_max)};
    while (step >= o.min_step_log10) {
      bool moved = false;
      const double cand[4][2] = {
          {lt + step, ln}, {lt - step, ln}, {lt, ln + step}, {lt, ln - step}};
      for (const auto& c : cand) {
        if (c[0] < bounds[0] || c[0] > bounds[1] || c[1] < bounds[2] || c[1] > bounds[3]) continue;
        const double v = objective(c[0], c[1]);
        if (v < best - 1e-12) {
          best = v;
          lt = c[0];
          ln = c[1];
          moved = true;
          break;
        }
      }
      if (!moved) step *= 0.5;
    }
    lr.objective = best;
    r.rounds.push_back(lr);
    if (std::abs(lt - lt0) < 1e-9 && std::abs(ln - ln0) < 1e-9) {
      r.converged = true;  // omega stopped changing
      break;
    }
  }
  r.T = std::pow(10.0, lt);
  r.nu = std::pow(10.0, ln);
  return r;
}

}  // namespace armeye
