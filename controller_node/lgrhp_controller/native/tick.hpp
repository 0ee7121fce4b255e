// What the tick's three translation units share. The tick is split so that the set-up compiles
// its parts in parallel: ProxSuite's dense solver, Pinocchio's text serialisation (Boost) and the
// rest (Pinocchio's algorithms, the C interface) each take 20-40 s of a compiler's time.
#pragma once

#include <pinocchio/multibody/fwd.hpp>

#include <Eigen/Core>
#include <memory>

namespace lgrhp_tick {

// Pinocchio's text serialisation (Model::saveToString) into ``model`` (tick_model_io.cpp).
// Throws std::exception on text that is not a model.
void load_model(pinocchio::Model& model, const char* text);

// ProxSuite's settings for every solve
struct QpSettings {
  double eps_abs = 1e-6;
  int max_iter = 1000, max_iter_in = 100;
};

// Dense ProxSuite solvers, one per key (a contact mode, or a mode's relaxed problem), each
// warm-started from its last solution (tick_qp.cpp).
class QpSolvers {
 public:
  QpSolvers();
  ~QpSolvers();
  // (solved, status): min 1/2 x'Hx + g'x s.t. Ax = b, l <= Cx <= u with key's solver; a failed
  // warm-started solve is repeated from a fresh solver (a false infeasibility report at contact
  // switches). x: the solution when solved; status: ProxSuite's QPSolverOutput as an int.
  bool solve(int key, const Eigen::Ref<const Eigen::MatrixXd>& H, const Eigen::Ref<const Eigen::VectorXd>& g,
             const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::VectorXd>& b,
             const Eigen::Ref<const Eigen::MatrixXd>& C, const Eigen::Ref<const Eigen::VectorXd>& l,
             const Eigen::Ref<const Eigen::VectorXd>& u, Eigen::VectorXd& x, int& status);
  QpSettings settings;

 private:
  struct Solvers;
  std::unique_ptr<Solvers> solvers_;
};

}  // namespace lgrhp_tick
