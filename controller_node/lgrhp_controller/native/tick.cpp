// The controller's tick in compiled code: what lgrhp_controller.tsid.WholeBodyController does per
// state (Pinocchio's terms, the QP function's inputs, the contact mode's compiled QP function,
// ProxSuite's warm-started solve, the whole robot's torques) without Python between the steps.
// It is the same computation as the Python path, step for step (tests/test_native_tick.py
// compares the two); Python keeps the reference, the plan schedule and the messages.
//
// A C interface for ctypes: one opaque handle, arrays passed as pointers to float64 buffers in
// the layouts documented at each function. Built once into the cache by
// lgrhp_controller.native_tick (``./lgrhp setup``). This file holds the C interface and
// Pinocchio's terms; tick_qp.cpp the QP solves and tick_model_io.cpp the models' deserialisation
// (tick.hpp: what they share).
#include <pinocchio/algorithm/centroidal-derivatives.hpp>
#include <pinocchio/algorithm/centroidal.hpp>
#include <pinocchio/algorithm/compute-all-terms.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/multibody.hpp>

#include <cmath>
#include <map>
#include <memory>
#include <vector>

#include "tick.hpp"

namespace {

using Eigen::Index;
using Eigen::MatrixXd;
using Eigen::VectorXd;
using casadi_int = long long int;
// a CasADi-generated function: f(arg, res, iw, w, mem)
using CasadiFunction = int (*)(const double**, double**, casadi_int*, double*, int);

constexpr int kLeft = 0, kRight = 1;
constexpr int kFootRef = 37;  // a foot's numbers in the reference (lgrhp_tick_compute)

// One contact mode's QP function with its input and output buffers (column-major, as CasADi).
struct QpFunction {
  CasadiFunction f = nullptr;
  std::vector<std::vector<double>> inputs, outputs;
  std::vector<const double*> arg;
  std::vector<double*> res;
  std::vector<casadi_int> iw;
  std::vector<double> w;
  int n = 0, n_eq = 0, n_in = 0, n_stance = 0;
};

struct Tick {
  pinocchio::Model qp_model, full_model;
  std::unique_ptr<pinocchio::Data> data, full_data;
  std::vector<int> q_map, v_map, active;  // QP q = full q[q_map]; v likewise; active: the QP's joints (na)
  int base_id = 0, sole_id[2] = {0, 0};
  VectorXd joint_posture_qp, tau_max_full, params;
  VectorXd q, v;  // the QP model's
  int contact_rows_per_foot = 0;
  std::map<int, QpFunction> functions;  // stance code -> function
  lgrhp_tick::QpSolvers solvers;        // keyed by stance code (+ 4: the relaxed problem)
  VectorXd zero_acceleration;           // (nv_qp,): the drifts' forward kinematics, not built per tick
};

// the function's input buffers, in lgrhp_controller.qp_function.input_shapes' order
enum Input {
  kMassMatrix, kNle, kAg, kDag, kV, kCom, kComVel, kBaseJac, kBaseDrift, kBaseVel, kBaseRotError, kQError,
  kComPosRef, kComVelRef, kComAccRef, kAngMomRef, kAngMomRateRef, kParams, kFootInputs
};

void frame_terms(Tick& t, int frame_id, double* jac, double* drift, double* vel) {
  const auto rf = pinocchio::LOCAL_WORLD_ALIGNED;
  Eigen::Map<Eigen::Matrix<double, 6, Eigen::Dynamic>> J(jac, 6, t.qp_model.nv);
  J.setZero();
  pinocchio::getFrameJacobian(t.qp_model, *t.data, frame_id, rf, J);
  (Eigen::Map<Eigen::Matrix<double, 6, 1>>(drift)) =
      pinocchio::getFrameClassicalAcceleration(t.qp_model, *t.data, frame_id, rf).toVector();
  (Eigen::Map<Eigen::Matrix<double, 6, 1>>(vel)) = pinocchio::getFrameVelocity(t.qp_model, *t.data, frame_id, rf).toVector();
}

}  // namespace

extern "C" {

// A tick for the QP model and the full model (Pinocchio's text serialisation), the index maps
// (q_map (nq_qp,), v_map (nv_qp,), active (na_qp,) indices into the full joints), the frames,
// the QP's joint posture (nq_qp - 7,), the full model's torque limits (na,), the QP function's
// params, ProxSuite's settings, and the rows of C per stance foot that bound its forces.
void* lgrhp_tick_new(const char* qp_model_text, const char* full_model_text, const int* q_map, const int* v_map,
                     const int* active, int base_id, int left_sole_id, int right_sole_id, const double* joint_posture_qp,
                     const double* tau_max_full, const double* params, int n_params, double eps_abs, int max_iter,
                     int max_iter_in, int contact_rows_per_foot) {
  auto t = new Tick();
  try {
    lgrhp_tick::load_model(t->qp_model, qp_model_text);
    lgrhp_tick::load_model(t->full_model, full_model_text);
  } catch (const std::exception&) {
    delete t;
    return nullptr;
  }
  t->data = std::make_unique<pinocchio::Data>(t->qp_model);
  t->full_data = std::make_unique<pinocchio::Data>(t->full_model);
  t->q_map.assign(q_map, q_map + t->qp_model.nq);
  t->v_map.assign(v_map, v_map + t->qp_model.nv);
  t->active.assign(active, active + (t->qp_model.nv - 6));
  t->base_id = base_id;
  t->sole_id[kLeft] = left_sole_id;
  t->sole_id[kRight] = right_sole_id;
  t->joint_posture_qp = Eigen::Map<const VectorXd>(joint_posture_qp, t->qp_model.nq - 7);
  t->tau_max_full = Eigen::Map<const VectorXd>(tau_max_full, t->full_model.nv - 6);
  t->params = Eigen::Map<const VectorXd>(params, n_params);
  t->solvers.settings = {eps_abs, max_iter, max_iter_in};
  t->contact_rows_per_foot = contact_rows_per_foot;
  t->q = VectorXd::Zero(t->qp_model.nq);
  t->v = VectorXd::Zero(t->qp_model.nv);
  t->zero_acceleration = VectorXd::Zero(t->qp_model.nv);
  return t;
}

void lgrhp_tick_free(void* handle) { delete static_cast<Tick*>(handle); }

// The compiled QP function of stance code (1 left, 2 right, 3 both; bit i: foot i in contact):
// its entry point, its work sizes, each input's and output's number of entries, and the QP's
// dimensions. Returns 0.
int lgrhp_tick_set_function(void* handle, int stance_code, void* entry, int sz_arg, int sz_res, int sz_iw, int sz_w,
                            int n_inputs, const int* input_sizes, int n_outputs, const int* output_sizes, int n, int n_eq,
                            int n_in) {
  auto& t = *static_cast<Tick*>(handle);
  QpFunction& f = t.functions[stance_code];
  f.f = reinterpret_cast<CasadiFunction>(entry);
  f.inputs.assign(n_inputs, {});
  for (int i = 0; i < n_inputs; ++i) f.inputs[i].assign(input_sizes[i], 0.0);
  f.outputs.assign(n_outputs, {});
  for (int i = 0; i < n_outputs; ++i) f.outputs[i].assign(output_sizes[i], 0.0);
  f.arg.assign(sz_arg, nullptr);
  f.res.assign(sz_res, nullptr);
  for (int i = 0; i < n_inputs; ++i) f.arg[i] = f.inputs[i].data();
  for (int i = 0; i < n_outputs; ++i) f.res[i] = f.outputs[i].data();
  f.iw.assign(sz_iw, 0);
  f.w.assign(sz_w, 0.0);
  f.n = n;
  f.n_eq = n_eq;
  f.n_in = n_in;
  f.n_stance = (stance_code & 1) + ((stance_code >> 1) & 1);
  std::copy(t.params.data(), t.params.data() + t.params.size(), f.inputs[kParams].data());
  return 0;
}

// Kinematics and dynamics at the full (q (nq,), v (nv,)): writes both soles' poses
// (soles_out (2, 12): position, then the rotation column-major) and the CoM (3,).
void lgrhp_tick_update(void* handle, const double* q_full, const double* v_full, double* soles_out, double* com_out) {
  auto& t = *static_cast<Tick*>(handle);
  const auto& m = t.qp_model;
  auto& d = *t.data;
  for (int i = 0; i < m.nq; ++i) t.q[i] = q_full[t.q_map[i]];
  for (int i = 0; i < m.nv; ++i) t.v[i] = v_full[t.v_map[i]];
  pinocchio::computeAllTerms(m, d, t.q, t.v);  // M, nle, joint Jacobians, CoM, Jcom, Ag
  pinocchio::updateFramePlacements(m, d);
  pinocchio::dccrba(m, d, t.q, t.v);  // Ag and its time derivative
  pinocchio::forwardKinematics(m, d, t.q, t.v, t.zero_acceleration);  // accelerations with dv = 0: drifts
  for (int foot = 0; foot < 2; ++foot) {
    const auto& placement = d.oMf[t.sole_id[foot]];
    (Eigen::Map<Eigen::Vector3d>(soles_out + 12 * foot)) = placement.translation();
    (Eigen::Map<Eigen::Matrix3d>(soles_out + 12 * foot + 3)) = placement.rotation();
  }
  (Eigen::Map<Eigen::Vector3d>(com_out)) = d.com[0];
}

// The torques for the state of the last update, tracking the reference ``ref``: com_pos, com_vel,
// com_acc, ang_mom, ang_mom_rate (5 x 3), then per foot (left, right) kFootRef = 37 numbers: pos
// (3), rot (9, column-major), vel (6), acc (6), max normal force (1), corner forces (12, (4, 3) row-major)
// (a swing foot's force entries unused). Writes tau_full (na,), dv_full (nv,), x (the QP's
// solution, up to nv_qp + 24), com (3,), ang_mom (3,), sole positions (2, 3), the ProxSuite status
// and whether the torque limits were dropped. Returns 0, or -1 when no QP solved.
static int compute_impl(void* handle, int stance_code, const double* ref, const double* q_full, double* tau_full,
                        double* dv_full, double* x_out, double* com_out, double* ang_mom_out, double* sole_pos_out,
                        int* status_out, int* relaxed_out) {
  auto& t = *static_cast<Tick*>(handle);
  const auto& m = t.qp_model;
  auto& d = *t.data;
  auto it = t.functions.find(stance_code);
  if (it == t.functions.end()) return -2;
  QpFunction& f = it->second;
  auto in = [&](int i) { return f.inputs[i].data(); };
  const int nv = m.nv;
  (Eigen::Map<MatrixXd>(in(kMassMatrix), nv, nv)) = d.M;
  (Eigen::Map<VectorXd>(in(kNle), nv)) = d.nle;
  (Eigen::Map<MatrixXd>(in(kAg), 6, nv)) = d.Ag;
  (Eigen::Map<MatrixXd>(in(kDag), 6, nv)) = d.dAg;
  (Eigen::Map<VectorXd>(in(kV), nv)) = t.v;
  (Eigen::Map<Eigen::Vector3d>(in(kCom))) = d.com[0];
  (Eigen::Map<Eigen::Vector3d>(in(kComVel))) = d.vcom[0];
  frame_terms(t, t.base_id, in(kBaseJac), in(kBaseDrift), in(kBaseVel));
  // the base upright, its yaw between the feet's yaws
  const Eigen::Matrix3d& rl = d.oMf[t.sole_id[kLeft]].rotation();
  const Eigen::Matrix3d& rr = d.oMf[t.sole_id[kRight]].rotation();
  const double yaw = std::atan2(rl(1, 0) + rr(1, 0), rl(0, 0) + rr(0, 0));
  const Eigen::Matrix3d base_rot_des = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const Eigen::Matrix3d base_error = base_rot_des * d.oMf[t.base_id].rotation().transpose();
  (Eigen::Map<Eigen::Vector3d>(in(kBaseRotError))) = pinocchio::log3(base_error);
  (Eigen::Map<VectorXd>(in(kQError), nv - 6)) = t.joint_posture_qp - t.q.tail(nv - 6);
  for (int i = 0; i < 5; ++i) std::copy(ref + 3 * i, ref + 3 * i + 3, in(kComPosRef + i));
  int next = kFootInputs;
  for (int foot = 0; foot < 2; ++foot) {
    const double* fr = ref + 15 + kFootRef * foot;
    const bool contact = (stance_code >> foot) & 1;
    frame_terms(t, t.sole_id[foot], in(next), in(next + 1), in(next + 2));
    const auto& placement = d.oMf[t.sole_id[foot]];
    if (contact) {
      (Eigen::Map<Eigen::Matrix3d>(in(next + 3))) = placement.rotation();
      std::copy(fr + 25, fr + 37, in(next + 4));
      in(next + 5)[0] = fr[24];
    } else {
      double* error = in(next + 3);
      (Eigen::Map<Eigen::Vector3d>(error)) = Eigen::Map<const Eigen::Vector3d>(fr) - placement.translation();
      const Eigen::Matrix3d rot_error = Eigen::Map<const Eigen::Matrix3d>(fr + 3) * placement.rotation().transpose();
      (Eigen::Map<Eigen::Vector3d>(error + 3)) = pinocchio::log3(rot_error);
      std::copy(fr + 12, fr + 18, in(next + 4));
      std::copy(fr + 18, fr + 24, in(next + 5));
    }
    next += 6;
  }
  f.f(f.arg.data(), f.res.data(), f.iw.data(), f.w.data(), 0);
  const Index n = f.n, n_eq = f.n_eq, n_in = f.n_in;
  Eigen::Map<const MatrixXd> H(f.outputs[0].data(), n, n), A(f.outputs[2].data(), n_eq, n), C(f.outputs[4].data(), n_in, n);
  Eigen::Map<const VectorXd> g(f.outputs[1].data(), n), b(f.outputs[3].data(), n_eq), l(f.outputs[5].data(), n_in),
      u(f.outputs[6].data(), n_in);
  VectorXd x;
  int status = 0;
  *relaxed_out = 0;
  if (!t.solvers.solve(stance_code, H, g, A, b, C, l, u, x, status)) {
    // No torques within the limits keep the stance feet flat with forces in their cones: solve
    // without the torque rows (the torques are clipped below) rather than give up.
    const Index rows = t.contact_rows_per_foot * f.n_stance;
    if (!t.solvers.solve(stance_code + 4, H, g, A, b, C.topRows(rows), l.head(rows), u.head(rows), x, status)) {
      *status_out = status;
      return -1;
    }
    *relaxed_out = 1;
  }
  *status_out = status;
  // the actuated rows of the dynamics: tau = M_j dv + h_j - Jc_j^T f, the torque limits' rows
  const Index torque_start = t.contact_rows_per_foot * f.n_stance;
  const VectorXd tau = C.middleRows(torque_start, nv - 6) * x + d.nle.tail(nv - 6);  // then the joint limits' rows
  Eigen::Map<const VectorXd> qf(q_full, t.full_model.nq);
  const VectorXd& gravity = pinocchio::computeGeneralizedGravity(t.full_model, *t.full_data, qf);
  Eigen::Map<VectorXd> tau_out(tau_full, t.full_model.nv - 6);
  tau_out = gravity.tail(t.full_model.nv - 6);
  for (Index i = 0; i < nv - 6; ++i) tau_out[t.active[i]] = tau[i];
  tau_out = tau_out.cwiseMax(-t.tau_max_full).cwiseMin(t.tau_max_full);
  Eigen::Map<VectorXd> dv_out(dv_full, t.full_model.nv);
  dv_out.setZero();
  for (Index i = 0; i < nv; ++i) dv_out[t.v_map[i]] = x[i];
  (Eigen::Map<VectorXd>(x_out, n)) = x;
  (Eigen::Map<Eigen::Vector3d>(com_out)) = d.com[0];
  (Eigen::Map<Eigen::Vector3d>(ang_mom_out)) = d.Ag.middleRows<3>(3) * t.v;
  for (int foot = 0; foot < 2; ++foot)
    (Eigen::Map<Eigen::Vector3d>(sole_pos_out + 3 * foot)) = d.oMf[t.sole_id[foot]].translation();
  return 0;
}

// lgrhp_tick_compute's work; returns -3 if the libraries threw (the node then repeats its
// last torques, as for an unsolved QP, instead of aborting at the C boundary)
int lgrhp_tick_compute(void* handle, int stance_code, const double* ref, const double* q_full, double* tau_full,
                       double* dv_full, double* x_out, double* com_out, double* ang_mom_out, double* sole_pos_out,
                       int* status_out, int* relaxed_out) {
  try {
    return compute_impl(handle, stance_code, ref, q_full, tau_full, dv_full, x_out, com_out, ang_mom_out, sole_pos_out,
                        status_out, relaxed_out);
  } catch (const std::exception&) {
    return -3;
  }
}

}  // extern "C"
