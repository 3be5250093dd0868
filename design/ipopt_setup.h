// What the two Ipopt drivers of `hoverlab tune` share (tune_ipopt.cpp for the
// PID gains, tune_lqr.cpp for the LQR weights): the options they set from the
// spec's [ipopt] table, Ipopt's return status in words, the bookkeeping of
// their NLPs and one timed solve.
#pragma once

#include <coin/IpIpoptApplication.hpp>
#include <coin/IpTNLP.hpp>

#include <Eigen/Dense>

#include <chrono>
#include <string>

#include "design/tune.h"
#include "design/tune_spec.h"

namespace hoverlab::design {

// Ipopt's final status as a phrase for messages and gains.json.
std::string IpoptStatusInWords(Ipopt::SolverReturn status);

// An initialised Ipopt application with the spec's settings, a limited-memory
// (L-BFGS) Hessian and the adaptive barrier update. Throws NumericalError
// "tune_failed" (subject "ipopt") when Ipopt rejects the options.
Ipopt::SmartPtr<Ipopt::IpoptApplication> MakeIpoptApplication(const IpoptSettings& settings);

// What both tuning NLPs keep for their driver: Ipopt's final status and
// constraint multipliers, the iteration count (reported to `progress` as
// Ipopt goes), and the wall time spent in the problem's own callbacks.
class TrackedTnlp : public Ipopt::TNLP {
 public:
  TrackedTnlp(TuneProgress progress, int max_iterations)
      : progress_(std::move(progress)), max_iterations_(max_iterations) {}

  bool intermediate_callback(Ipopt::AlgorithmMode, Ipopt::Index iter, Ipopt::Number, Ipopt::Number,
                             Ipopt::Number, Ipopt::Number, Ipopt::Number, Ipopt::Number, Ipopt::Number,
                             Ipopt::Number, Ipopt::Index, const Ipopt::IpoptData*,
                             Ipopt::IpoptCalculatedQuantities*) override {
    iterations_ = iter;
    if (progress_) progress_(iter, max_iterations_);
    return true;
  }

  Ipopt::SolverReturn status() const { return status_; }
  const Eigen::VectorXd& multipliers() const { return multipliers_; }
  int iterations() const { return iterations_; }
  double evaluation_seconds() const { return evaluation_seconds_; }

 protected:
  // From finalize_solution: the status and the m constraint multipliers.
  void RecordFinish(Ipopt::SolverReturn status, const Ipopt::Number* lambda, Ipopt::Index m) {
    status_ = status;
    multipliers_ = Eigen::Map<const Eigen::VectorXd>(lambda, m);
  }
  // The sparsity structure of a dense m x n constraint Jacobian, row by row
  // (what eval_jac_g gives when Ipopt asks without values).
  static void DenseJacobianStructure(Ipopt::Index m, Ipopt::Index n, Ipopt::Index* rows, Ipopt::Index* cols) {
    for (int i = 0, k = 0; i < m; ++i)
      for (int j = 0; j < n; ++j, ++k) {
        rows[k] = i;
        cols[k] = j;
      }
  }
  // Counts the time since `start` as callback time.
  void AddEvaluationTime(std::chrono::steady_clock::time_point start) {
    evaluation_seconds_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  }

 private:
  TuneProgress progress_;
  int max_iterations_ = 0;
  Ipopt::SolverReturn status_ = Ipopt::UNASSIGNED;
  Eigen::VectorXd multipliers_;
  int iterations_ = 0;
  double evaluation_seconds_ = 0;
};

// What one Ipopt solve leaves for the result: its status, its iteration count
// and the times of the TuneTiming fields up to the end of the solve
// (setup_s, inside_ipopt_s, evaluations_s; after_s and total_s stay for the
// caller, from `finished`).
struct IpoptRun {
  std::string status;     // IpoptStatusInWords
  int iterations = 0;     // Ipopt's count when it keeps statistics, else the callbacks'
  TuneTiming timing;
  std::chrono::steady_clock::time_point finished;  // when OptimizeTNLP returned
};

// Solves `nlp` with MakeIpoptApplication(settings), timing the set-up from
// `started` (so it includes making the application). Throws what
// MakeIpoptApplication throws.
IpoptRun RunIpoptTimed(const IpoptSettings& settings, TrackedTnlp& nlp,
                       std::chrono::steady_clock::time_point started);

}  // namespace hoverlab::design
