// PETS 2009 S2L1 View_001 (= OpenCV's sample video vtest.avi: same scene, size and length): its
// published projection matrix (Tsai calibration, millimetres; as quoted in the public repository
// gustavofuhr/selfcalib_poles, nonlinear_optimization/pets_config.m) as K and the world's up (+Z,
// the ground plane is Z = 0) in camera axes (x right, y down, z away). Used by focal_check, up_check.
#pragma once

#include <Eigen/Dense>

namespace reenact::bench {

struct Calibration {
  Eigen::Matrix3d K;
  Eigen::Vector3d up;  // world +Z in camera axes
};

inline Calibration pets09_view001() {
  Eigen::Matrix<double, 3, 4> P;
  P << 0.000092758253702, -0.000079086639724, -0.000015319476449, 1.248195750930406,  //
      -0.000009234442978, 0.000001295124261, -0.000122402299869, 0.622898830135874,    //
      0.000000077919286, 0.000000055889203, -0.000000028372202, 0.003546929854700;
  P *= 1e7;
  const Eigen::Matrix3d M = P.leftCols<3>();
  // M = K R with K upper triangular: K K^T = M M^T; a Cholesky factor of the reversed matrix, reversed.
  Eigen::Matrix3d J = Eigen::Matrix3d::Zero();
  J(0, 2) = J(1, 1) = J(2, 0) = 1;
  const Eigen::Matrix3d L = Eigen::LLT<Eigen::Matrix3d>(J * M * M.transpose() * J).matrixL();
  Calibration c;
  c.K = J * L * J;
  c.K /= c.K(2, 2);
  const Eigen::Matrix3d R = c.K.inverse() * M / (c.K.inverse() * M).row(2).norm();
  c.up = R.col(2).normalized() * (R.determinant() < 0 ? -1 : 1);
  if (c.up.y() > 0) c.up = -c.up;  // a camera above the ground: up points to the image top (y < 0)
  return c;
}

}  // namespace reenact::bench
