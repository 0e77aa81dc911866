#include "maploc/common/map_feature.hpp"

#include <algorithm>
#include <cmath>
#include <utility>

#include <nanoflann.hpp>

namespace maploc {

struct FeatureIndex::Tree {
  struct Adaptor {
    const std::vector<MapFeature>* f;
    size_t kdtree_get_point_count() const { return f->size(); }
    double kdtree_get_pt(size_t i, size_t d) const { return (*f)[i].p_map[static_cast<int>(d)]; }
    template <class B> bool kdtree_get_bbox(B&) const { return false; }
  };
  using Index = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<double, Adaptor, double>,
                                                    Adaptor, 2, uint32_t>;
  Adaptor adaptor;
  Index index;
  explicit Tree(const std::vector<MapFeature>* f)
      : adaptor{f}, index(2, adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(10)) {
    index.buildIndex();
  }
};

FeatureIndex::FeatureIndex() : FeatureIndex(std::vector<MapFeature>{}) {}

FeatureIndex::FeatureIndex(std::vector<MapFeature> features) : features_(std::move(features)) {
  // The tree points into features_; FeatureIndex copies share both through the same Tree, so
  // it must reference a stable vector: keep a private copy inside the shared state.
  auto holder = std::make_shared<std::pair<std::vector<MapFeature>, std::unique_ptr<Tree>>>();
  holder->first = features_;
  holder->second = std::make_unique<Tree>(&holder->first);
  tree_ = std::shared_ptr<const Tree>(holder, holder->second.get());
}

std::vector<FeatureNeighbour> FeatureIndex::WithinRadius(const Eigen::Vector2d& p_map, double radius_m) const {
  std::vector<FeatureNeighbour> out;
  if (features_.empty() || !(radius_m > 0.0)) return out;
  std::vector<std::pair<uint32_t, double>> matches;
  const double q[2] = {p_map.x(), p_map.y()};
  tree_->index.radiusSearch(q, radius_m * radius_m, matches, nanoflann::SearchParams(32, 0.0f, true));
  out.reserve(matches.size());
  for (const auto& m : matches) out.push_back({static_cast<int>(m.first), std::sqrt(m.second)});
  return out;
}

size_t FeatureIndex::CountWithinRadius(const Eigen::Vector2d& p_map, double radius_m) const {
  if (features_.empty()) return 0;
  std::vector<std::pair<uint32_t, double>> matches;
  const double q[2] = {p_map.x(), p_map.y()};
  return tree_->index.radiusSearch(q, radius_m * radius_m, matches, nanoflann::SearchParams(32, 0.0f, false));
}

size_t FeatureIndex::KNearest(const Eigen::Vector2d& p_map, size_t k, uint32_t* indices, double* dist2_m2) const {
  if (features_.empty() || k == 0) return 0;
  const double q[2] = {p_map.x(), p_map.y()};
  return tree_->index.knnSearch(q, k, indices, dist2_m2);
}

std::vector<FeatureNeighbour> FeatureIndex::KNearest(const Eigen::Vector2d& p_map, size_t k) const {
  std::vector<FeatureNeighbour> out;
  k = std::min(k, features_.size());
  if (k == 0) return out;
  std::vector<uint32_t> idx(k);
  std::vector<double> d2(k);
  const size_t found = KNearest(p_map, k, idx.data(), d2.data());
  for (size_t i = 0; i < found; ++i) out.push_back({static_cast<int>(idx[i]), std::sqrt(d2[i])});
  return out;
}

FeatureNeighbour FeatureIndex::Nearest(const Eigen::Vector2d& p_map) const {
  const auto k = KNearest(p_map, 1);
  return k.empty() ? FeatureNeighbour{} : k[0];
}

}  // namespace maploc
