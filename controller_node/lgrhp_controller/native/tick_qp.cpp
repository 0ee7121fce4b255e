// The tick's QP solves: ProxSuite's dense solver, warm-started per contact mode (see tick.hpp).
#include <proxsuite/proxqp/dense/dense.hpp>

#include <cmath>
#include <map>

#include "tick.hpp"

namespace lgrhp_tick {

struct QpSolvers::Solvers {
  struct Solver {
    std::unique_ptr<proxsuite::proxqp::dense::QP<double>> qp;
    bool initialised = false;
  };
  std::map<int, Solver> by_key;
};

QpSolvers::QpSolvers() : solvers_(std::make_unique<Solvers>()) {}
QpSolvers::~QpSolvers() = default;

bool QpSolvers::solve(int key, const Eigen::Ref<const Eigen::MatrixXd>& H, const Eigen::Ref<const Eigen::VectorXd>& g,
                      const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::VectorXd>& b,
                      const Eigen::Ref<const Eigen::MatrixXd>& C, const Eigen::Ref<const Eigen::VectorXd>& l,
                      const Eigen::Ref<const Eigen::VectorXd>& u, Eigen::VectorXd& x, int& status) {
  using namespace proxsuite::proxqp;
  auto fresh = [&]() {
    auto qp = std::make_unique<dense::QP<double>>(H.rows(), A.rows(), C.rows());
    qp->settings.eps_abs = settings.eps_abs;
    qp->settings.max_iter = settings.max_iter;
    qp->settings.max_iter_in = settings.max_iter_in;
    qp->settings.verbose = false;
    qp->settings.initial_guess = InitialGuessStatus::WARM_START_WITH_PREVIOUS_RESULT;
    return qp;
  };
  auto& s = solvers_->by_key[key];
  for (int attempt = 0; attempt < 2; ++attempt) {
    if (!s.qp || attempt == 1) {
      s.qp = fresh();
      s.initialised = false;
    }
    if (!s.initialised) {
      s.qp->init(H, g, A, b, C, l, u);
      s.initialised = true;
    } else {
      s.qp->update(H, g, A, b, C, l, u);
    }
    s.qp->solve();
    status = static_cast<int>(s.qp->results.info.status);
    const bool solved = s.qp->results.info.status == QPSolverOutput::PROXQP_SOLVED ||
                        s.qp->results.info.status == QPSolverOutput::PROXQP_SOLVED_CLOSEST_PRIMAL_FEASIBLE;
    if (solved && std::isfinite(s.qp->results.x.sum())) {
      x = s.qp->results.x;
      return true;
    }
  }
  return false;
}

}  // namespace lgrhp_tick
