// lti::SparseRows: the products over a matrix's nonzeros equal the dense products, for dynamic and
// fixed-size operands, and take no allocation.
#include "controllers/lti/sparse_rows.hpp"

#include <gtest/gtest.h>

#include <random>

#include "tests/unit/support/allocation_counter.hpp"

namespace otolith::lti {
namespace {

// A matrix with about `density` of its entries not zero, some rows empty.
Eigen::MatrixXd sparse_matrix(int rows, int cols, double density, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> value(-3.0, 3.0), pick(0.0, 1.0);
  Eigen::MatrixXd a = Eigen::MatrixXd::Zero(rows, cols);
  for (int r = 0; r < rows; ++r) {
    if (r % 7 == 3) continue;  // an empty row
    for (int c = 0; c < cols; ++c)
      if (pick(rng) < density) a(r, c) = value(rng);
  }
  return a;
}

TEST(SparseRows, ProductsEqualTheDenseOnes) {
  for (const double density : {0.0, 0.13, 0.5, 1.0}) {
    const Eigen::MatrixXd a = sparse_matrix(40, 34, density, 7);
    SparseRows s;
    s.assign(a);
    EXPECT_EQ(s.rows(), 40);
    EXPECT_EQ(s.cols(), 34);
    EXPECT_EQ(s.nonzeros(), (a.array() != 0.0).count());
    const Eigen::VectorXd x = Eigen::VectorXd::LinSpaced(34, -1.7, 2.3);
    Eigen::VectorXd y(40);
    s.multiply(x, y);
    EXPECT_LE((y - a * x).cwiseAbs().maxCoeff(), 1e-13) << "density " << density;
    Eigen::VectorXd z = Eigen::VectorXd::Constant(40, 0.5);
    s.multiply_add(-2.0, x, z);
    EXPECT_LE((z - (Eigen::VectorXd::Constant(40, 0.5) - 2.0 * (a * x))).cwiseAbs().maxCoeff(), 1e-12);
  }
}

TEST(SparseRows, FixedSizeOperandsAndSegmentsAsOutput) {
  // The vestibular model's shape: 15 states, block diagonal.
  Eigen::Matrix<double, 15, 15> a = Eigen::Matrix<double, 15, 15>::Zero();
  for (int b = 0; b < 5; ++b)
    a.block<3, 3>(3 * b, 3 * b) = Eigen::Matrix3d::Constant(0.1 * (b + 1)) + Eigen::Matrix3d::Identity();
  SparseRows s;
  s.assign(a);
  EXPECT_EQ(s.nonzeros(), 45);
  Eigen::Matrix<double, 15, 1> x;
  for (int i = 0; i < 15; ++i) x(i) = 0.3 * i - 2.0;
  Eigen::Matrix<double, 15, 1> y;
  s.multiply(x, y);
  EXPECT_LE((y - a * x).cwiseAbs().maxCoeff(), 1e-14);
  Eigen::VectorXd big = Eigen::VectorXd::Zero(20);
  s.multiply(x, big.segment(3, 15));  // into a block of a larger vector
  EXPECT_LE((big.segment(3, 15) - a * x).cwiseAbs().maxCoeff(), 1e-14);
  EXPECT_EQ(big.head(3).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ(big.tail(2).cwiseAbs().maxCoeff(), 0.0);
}

TEST(SparseRows, ProductsDoNotAllocate) {
  const Eigen::MatrixXd a = sparse_matrix(2600, 34, 0.13, 11);
  SparseRows s;
  s.assign(a);
  const Eigen::VectorXd x = Eigen::VectorXd::Ones(34);
  Eigen::VectorXd y(2600);
  testing::AllocationGuard guard;
  s.multiply(x, y);
  s.multiply_add(0.5, x, y);
  EXPECT_EQ(guard.count(), 0u);
}

}  // namespace
}  // namespace otolith::lti
