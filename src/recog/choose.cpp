// The choice of a consistent set within one group of conflicting hypotheses (Search::select).
#include "recog/internal.hpp"

#include <algorithm>

namespace facet::recog::detail {

std::vector<std::size_t> chooseIn(const std::vector<std::size_t>& group, const std::vector<Candidate>& v,
                                  const std::vector<std::vector<char>>& conflict, std::size_t exact_max) {
  const auto w = [&](std::size_t k) { return std::max(0.0, v[k].weight); };
  std::vector<std::size_t> best, current;
  if (group.size() <= exact_max) {
    std::vector<double> rest(group.size() + 1, 0.0);  // weight of group[i..] for the bound
    for (std::size_t i = group.size(); i-- > 0;) rest[i] = rest[i + 1] + w(group[i]);
    double best_w = -1.0;
    const auto search = [&](auto&& self, std::size_t i, double cur_w) -> void {
      if (cur_w + rest[i] <= best_w) return;
      if (i == group.size()) {
        best_w = cur_w;
        best = current;
        return;
      }
      const std::size_t k = group[i];
      if (std::none_of(current.begin(), current.end(), [&](std::size_t c) { return conflict[k][c] != 0; })) {
        current.push_back(k);
        self(self, i + 1, cur_w + w(k));
        current.pop_back();
      }
      self(self, i + 1, cur_w);
    };
    search(search, 0, 0.0);
    return best;
  }
  for (std::size_t k : group) {
    if (std::none_of(best.begin(), best.end(), [&](std::size_t c) { return conflict[k][c] != 0; })) best.push_back(k);
  }
  // Single swaps: a left-out hypothesis in, its conflicts out, while that gains weight.
  for (int round = 0; round < 8; ++round) {
    bool improved = false;
    for (std::size_t k : group) {
      if (std::find(best.begin(), best.end(), k) != best.end()) continue;
      double lost = 0.0;
      for (std::size_t c : best) lost += conflict[k][c] ? w(c) : 0.0;
      if (w(k) <= lost + 1e-12) continue;
      std::erase_if(best, [&](std::size_t c) { return conflict[k][c] != 0; });
      best.push_back(k);
      improved = true;
    }
    if (!improved) break;
  }
  return best;
}

}  // namespace facet::recog::detail
