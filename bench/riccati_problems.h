// The benchmark problems shared by riccati_bench.cpp and the SLICOT peer
// (compare_riccati_slicot.cpp): a 12-state quadrotor hover model, the same
// with first-order actuator lags (16 states), and its 500 Hz ZOH model.
// Text format written by WriteProblem: "n m", then A, B, Q, R row by row.
#pragma once

#include <Eigen/Dense>
#include <fstream>
#include <string>
#include <unsupported/Eigen/MatrixFunctions>

namespace hoverlab::bench {

struct Problem {
  Eigen::MatrixXd A, B, Q, R;
};

// 12 states x y z vx vy vz roll pitch yaw p q r; inputs thrust, tau_x, tau_y, tau_z.
inline Problem Hover12() {
  const double g = 9.81, mass = 1.2, Ixx = 0.011, Iyy = 0.013, Izz = 0.021, drag = 0.3;
  Problem p;
  p.A = Eigen::MatrixXd::Zero(12, 12);
  p.B = Eigen::MatrixXd::Zero(12, 4);
  for (int i = 0; i < 3; ++i) p.A(i, 3 + i) = 1;
  for (int i = 0; i < 3; ++i) p.A(3 + i, 3 + i) = -drag / mass;
  p.A(3, 7) = g;
  p.A(4, 6) = -g;
  for (int i = 0; i < 3; ++i) p.A(6 + i, 9 + i) = 1;
  p.B(5, 0) = 1 / mass;
  p.B(9, 1) = 1 / Ixx;
  p.B(10, 2) = 1 / Iyy;
  p.B(11, 3) = 1 / Izz;
  Eigen::VectorXd q(12);
  q << 4, 4, 10, 1, 1, 2, 3, 3, 2, 0.1, 0.1, 0.1;  // Bryson-like
  p.Q = q.asDiagonal();
  p.R = Eigen::Vector4d(0.05, 20, 20, 10).asDiagonal();
  return p;
}

// Hover12 driven through first-order actuator lags (time constant tau).
inline Problem Hover16() {
  const Problem h = Hover12();
  const double tau = 0.03;
  Problem p;
  p.A = Eigen::MatrixXd::Zero(16, 16);
  p.A.topLeftCorner(12, 12) = h.A;
  p.A.topRightCorner(12, 4) = h.B;
  p.A.bottomRightCorner(4, 4) = -Eigen::MatrixXd::Identity(4, 4) / tau;
  p.B = Eigen::MatrixXd::Zero(16, 4);
  p.B.bottomRows(4) = Eigen::MatrixXd::Identity(4, 4) / tau;
  p.Q = Eigen::MatrixXd::Zero(16, 16);
  p.Q.topLeftCorner(12, 12) = h.Q;
  p.Q.bottomRightCorner(4, 4) = 0.01 * Eigen::MatrixXd::Identity(4, 4);
  p.R = h.R;
  return p;
}

// Zero-order hold of a continuous problem at rate_hz (exact, by the
// exponential of [A B; 0 0] dt); Q and R are scaled by dt.
inline Problem ZeroOrderHold(const Problem& c, double rate_hz) {
  const double dt = 1.0 / rate_hz;
  const Eigen::Index n = c.A.rows(), m = c.B.cols();
  Eigen::MatrixXd M = Eigen::MatrixXd::Zero(n + m, n + m);
  M.topLeftCorner(n, n) = c.A * dt;
  M.topRightCorner(n, m) = c.B * dt;
  const Eigen::MatrixXd E = M.exp();
  Problem d;
  d.A = E.topLeftCorner(n, n);
  d.B = E.topRightCorner(n, m);
  d.Q = c.Q * dt;
  d.R = c.R * dt;
  return d;
}

// The same problem in rotated state coordinates x = T z with a fixed
// orthogonal T (Householder QR of a seeded random matrix): identical
// eigenstructure and solution X_T = T' X T, but no exact zeros, so the
// solver's exact decoupling (riccati.cpp) cannot split it. Benchmarks the
// general dense path on the same vehicle.
inline Problem Rotated(const Problem& p) {
  const Eigen::Index n = p.A.rows();
  Eigen::MatrixXd M(n, n);
  unsigned state = 12345u;
  for (Eigen::Index j = 0; j < n; ++j) {
    for (Eigen::Index i = 0; i < n; ++i) {
      state = state * 1664525u + 1013904223u;  // LCG: the same matrix everywhere
      M(i, j) = static_cast<double>(state >> 8) / static_cast<double>(1u << 24) - 0.5;
    }
  }
  const Eigen::MatrixXd T = Eigen::HouseholderQR<Eigen::MatrixXd>(M).householderQ();
  Problem r;
  r.A = T.transpose() * p.A * T;
  r.B = T.transpose() * p.B;
  r.Q = T.transpose() * p.Q * T;
  r.Q = 0.5 * (r.Q + r.Q.transpose()).eval();
  r.R = p.R;
  return r;
}

inline void WriteProblem(const Problem& p, const std::string& path) {
  std::ofstream out(path);
  out.precision(17);
  out << p.A.rows() << " " << p.B.cols() << "\n";
  for (const Eigen::MatrixXd* M : {&p.A, &p.B, &p.Q, &p.R}) {
    for (Eigen::Index i = 0; i < M->rows(); ++i) {
      for (Eigen::Index j = 0; j < M->cols(); ++j) out << (*M)(i, j) << (j + 1 < M->cols() ? " " : "\n");
    }
  }
}

inline Problem ReadProblem(const std::string& path) {
  std::ifstream in(path);
  int n = 0, m = 0;
  in >> n >> m;
  Problem p;
  p.A.resize(n, n);
  p.B.resize(n, m);
  p.Q.resize(n, n);
  p.R.resize(m, m);
  for (Eigen::MatrixXd* M : {&p.A, &p.B, &p.Q, &p.R}) {
    for (Eigen::Index i = 0; i < M->rows(); ++i)
      for (Eigen::Index j = 0; j < M->cols(); ++j) in >> (*M)(i, j);
  }
  return p;
}

}  // namespace hoverlab::bench
