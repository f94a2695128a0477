// A constant dense matrix's nonzeros by row (compressed sparse rows), for matrix-vector products
// that skip its structural zeros. The MPC's condensed workspace rows read a few of the plant's
// states each (13 % of the entries are not zero) and the vestibular model is one small block per
// channel (17 %); at the platform rate their dense products ran hundreds of times per step over
// mostly zeros. Eigen's SparseMatrix would do as well; this is the few lines it takes, with the
// product into a preallocated vector of any Eigen type (fixed-size ones included) and no
// allocation outside assign().
#pragma once

#include <Eigen/Dense>
#include <vector>

namespace otolith::lti {

class SparseRows {
 public:
  using Index = Eigen::Index;

  SparseRows() = default;

  /// The nonzeros of `a` (allocates).
  template <typename Derived>
  void assign(const Eigen::MatrixBase<Derived>& a) {
    rows_ = a.rows();
    cols_ = a.cols();
    start_.assign(static_cast<std::size_t>(rows_ + 1), 0);
    values_.clear();
    columns_.clear();
    for (Index r = 0; r < rows_; ++r) {
      for (Index c = 0; c < cols_; ++c) {
        const double v = a(r, c);
        if (v == 0.0) continue;
        values_.push_back(v);
        columns_.push_back(static_cast<int>(c));
      }
      start_[static_cast<std::size_t>(r + 1)] = static_cast<int>(values_.size());
    }
  }

  /// y = A x, y a vector of rows() entries (no allocation; y must not alias x).
  template <typename X, typename Y>
  void multiply(const Eigen::MatrixBase<X>& x, const Eigen::MatrixBase<Y>& y) const {
    auto& out = const_cast<Eigen::MatrixBase<Y>&>(y);  // Eigen's idiom: a block is a temporary
    for (Index r = 0; r < rows_; ++r) out(r) = row_dot(r, x);
  }

  /// y += t·A x.
  template <typename X, typename Y>
  void multiply_add(double t, const Eigen::MatrixBase<X>& x, const Eigen::MatrixBase<Y>& y) const {
    auto& out = const_cast<Eigen::MatrixBase<Y>&>(y);
    for (Index r = 0; r < rows_; ++r) out(r) += t * row_dot(r, x);
  }

  Index rows() const { return rows_; }
  Index cols() const { return cols_; }
  /// Entries that are not zero.
  Index nonzeros() const { return static_cast<Index>(values_.size()); }

 private:
  template <typename X>
  double row_dot(Index r, const Eigen::MatrixBase<X>& x) const {
    double s = 0.0;
    const int end = start_[static_cast<std::size_t>(r + 1)];
    for (int j = start_[static_cast<std::size_t>(r)]; j < end; ++j)
      s += values_[static_cast<std::size_t>(j)] * x(columns_[static_cast<std::size_t>(j)]);
    return s;
  }

  Index rows_ = 0, cols_ = 0;
  std::vector<int> start_;  // row r's nonzeros are [start[r], start[r+1])
  std::vector<double> values_;
  std::vector<int> columns_;
};

}  // namespace otolith::lti
