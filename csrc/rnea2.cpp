// Exact second derivatives of RNEA for tripod_opt, behind a C ABI for ctypes
// (src/tripod_opt/model/native.py): pin 4.1's Python bindings lack
// ComputeRNEASecondOrderDerivatives, the C++ library has it.
//
// The model arrives as Pinocchio's own text serialisation (pin.Model.saveToString),
// so the C++ side evaluates exactly the model Python built, without parsing the URDF again.
//
// Output layout, per point, row-major: t[i][j][k] = Pinocchio's tensor T(i, j, k),
// i.e. the tensor's indices in the order Pinocchio names them; which index is which
// variable is decided (and tested) on the Python side.
//
// How it is built: every entry point is one loop over points (`over_points`: the points split over
// threads, each thread with its own Pinocchio Data, a failure reported through `error`), and its body
// is made of the small per-point steps below (`second_order`, `store`, `frame_jacobians`, …), each
// written once and shared by the entry points that need it.

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <exception>
#include <mutex>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "pinocchio/config.hpp"
#include "pinocchio/algorithm/crba.hpp"
#include "pinocchio/algorithm/frames.hpp"
#include "pinocchio/algorithm/kinematics.hpp"
#include "pinocchio/algorithm/jacobian.hpp"
#include "pinocchio/algorithm/rnea.hpp"
#include "pinocchio/algorithm/rnea-derivatives.hpp"
#include "pinocchio/algorithm/rnea-second-order-derivatives.hpp"
#include "pinocchio/serialization.hpp"

#define RNEA2_API extern "C" __attribute__((visibility("default")))

namespace
{
  // One worker's scratch space: Pinocchio's Data is not shared between threads.
  struct Worker
  {
    explicit Worker(const pinocchio::Model & model)
    : data(model)
    , frame_jacobian(pinocchio::Data::Matrix6x::Zero(6, model.nv))
    {
    }
    pinocchio::Data data;
    pinocchio::Data::Matrix6x frame_jacobian;
  };

  struct Handle
  {
    pinocchio::Model model;
    std::vector<pinocchio::FrameIndex> frames;
    // Workers kept between calls: building a Data costs more than a small call's work (the simulation asks
    // for a handful of states 4 times per step). A call that finds them busy builds its own.
    mutable std::mutex pool_mutex;
    mutable std::vector<Worker> pool;
  };

  constexpr int MIN_POINTS_PER_THREAD = 16; // below this, starting a thread costs more than it saves

  using ConstVec = Eigen::Map<const Eigen::VectorXd>;
  using RowMajor6x = Eigen::Matrix<double, 6, Eigen::Dynamic, Eigen::RowMajor>;
  using RowMajorX = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  using Tensors = std::array<const pinocchio::Data::Tensor3x *, 4>; // ∂²τ/∂q∂q, ∂v∂v, ∂q∂v, ∂a∂q

  // Run body(worker, first, last) over [0, m) split into `threads` contiguous chunks (1: this thread only).
  template<typename Body>
  void parallel(const Handle & h, int m, int threads, Body body)
  {
    threads = std::max(1, std::min(threads, m / MIN_POINTS_PER_THREAD));
    std::unique_lock<std::mutex> lock(h.pool_mutex, std::try_to_lock);
    std::vector<Worker> own;
    std::vector<Worker> & workers = lock.owns_lock() ? h.pool : own;
    workers.reserve(static_cast<std::size_t>(threads));
    while (workers.size() < static_cast<std::size_t>(threads))
      workers.emplace_back(h.model);
    std::vector<std::thread> pool;
    std::vector<std::exception_ptr> failures(static_cast<std::size_t>(threads));
    const int chunk = (m + threads - 1) / threads;
    for (int t = 0; t < threads; ++t)
    {
      const int first = t * chunk, last = std::min(m, first + chunk);
      auto run = [&, t, first, last]() {
        try
        {
          body(workers[static_cast<std::size_t>(t)], first, last);
        }
        catch (...)
        {
          failures[static_cast<std::size_t>(t)] = std::current_exception();
        }
      };
      if (t + 1 == threads)
        run();
      else
        pool.emplace_back(run);
    }
    for (auto & thread : pool)
      thread.join();
    for (auto & failure : failures)
      if (failure)
        std::rethrow_exception(failure);
  }

  void set_error(char * error, int size, const char * message)
  {
    if (error == nullptr || size <= 0)
      return;
    std::strncpy(error, message, static_cast<std::size_t>(size) - 1);
    error[size - 1] = '\0';
  }

  // The loop of every batched entry point: step(h, worker, p) for each point p of [0, m), the points split
  // over `threads` threads. Returns 0, or 1 with the reason in `error`.
  template<typename Step>
  int over_points(void * handle, int m, int threads, char * error, int error_size, Step step)
  {
    try
    {
      const Handle & h = *static_cast<const Handle *>(handle);
      parallel(h, m, threads, [&](Worker & w, int first, int last) {
        for (Eigen::Index p = first; p < last; ++p)
          step(h, w, p);
      });
      return 0;
    }
    catch (const std::exception & e)
    {
      set_error(error, error_size, e.what());
      return 1;
    }
  }

  // --- the per-point steps ---------------------------------------------------------------------------------

  // Point p of the row-major (m, nq) / (m, nv) arrays q, v and a.
  struct State
  {
    State(const pinocchio::Model & model, const double * q, const double * v, const double * a, Eigen::Index p)
    : q(q + p * model.nq, model.nq)
    , v(v + p * model.nv, model.nv)
    , a(a + p * model.nv, model.nv)
    {
    }
    ConstVec q, v, a;
  };

  // A square matrix into point p's (nv, nv) block of a row-major (m, nv, nv) output.
  template<typename Matrix>
  void store(const Matrix & matrix, double * out, Eigen::Index p)
  {
    const Eigen::Index n = matrix.rows();
    Eigen::Map<RowMajorX>(out + p * n * n, n, n) = matrix;
  }

  // M's lower triangle from its upper one (Pinocchio fills the upper).
  void symmetrise(Eigen::MatrixXd & mass)
  {
    mass.triangularView<Eigen::StrictlyLower>() = mass.transpose().triangularView<Eigen::StrictlyLower>();
  }

  // The frames' LOCAL_WORLD_ALIGNED Jacobians of point p into the (m, n_frames, 6, nv) output, from the
  // joint placements and Jacobians (data.oMi, data.J) the point's pass left in the worker's Data.
  void frame_jacobians(const Handle & h, Worker & w, Eigen::Index p, double * out)
  {
    const Eigen::Index nv = h.model.nv, n_frames = static_cast<Eigen::Index>(h.frames.size());
    for (Eigen::Index f = 0; f < n_frames; ++f)
    {
      w.frame_jacobian.setZero(); // getFrameJacobian writes only the columns of supporting joints
      pinocchio::getFrameJacobian(h.model, w.data, h.frames[f], pinocchio::LOCAL_WORLD_ALIGNED, w.frame_jacobian);
      Eigen::Map<RowMajor6x>(out + (p * n_frames + f) * 6 * nv, 6, nv) = w.frame_jacobian;
    }
  }

  // ComputeRNEASecondOrderDerivatives at one state, into the worker's Data; its four tensors.
  Tensors second_order(const Handle & h, Worker & w, const State & x)
  {
    pinocchio::Data & data = w.data;
    // Pinocchio's precondition: the outputs must be zero on entry (it writes only the entries
    // that the kinematic tree makes nonzero; pin 4.1 assigns those, but the contract is what we rely on)
    data.d2tau_dqdq.setZero();
    data.d2tau_dvdv.setZero();
    data.d2tau_dqdv.setZero();
    data.d2tau_dadq.setZero();
    pinocchio::ComputeRNEASecondOrderDerivatives(
      h.model, data, x.q, x.v, x.a, data.d2tau_dqdq, data.d2tau_dvdv, data.d2tau_dqdv, data.d2tau_dadq);
    return {&data.d2tau_dqdq, &data.d2tau_dvdv, &data.d2tau_dqdv, &data.d2tau_dadq};
  }

  // T(i, j, k) → out[(i * n + j) * n + k]; Eigen's Tensor is column-major, so this is a transpose
  void copy_tensor(const pinocchio::Data::Tensor3x & tensor, double * out)
  {
    const Eigen::Index n = tensor.dimension(0);
    for (Eigen::Index i = 0; i < n; ++i)
      for (Eigen::Index j = 0; j < n; ++j)
        for (Eigen::Index k = 0; k < n; ++k)
          out[(i * n + j) * n + k] = tensor(i, j, k);
  }

  // out[j * n + k] = Σ_i w_i T(i, j, k): the tensor contracted with weights over its first index
  void contract_tensor(const pinocchio::Data::Tensor3x & tensor, const double * w, double * out)
  {
    const Eigen::Index n = tensor.dimension(0);
    for (Eigen::Index j = 0; j < n; ++j)
      for (Eigen::Index k = 0; k < n; ++k)
      {
        double sum = 0.0;
        for (Eigen::Index i = 0; i < n; ++i)
          sum += w[i] * tensor(i, j, k);
        out[j * n + k] = sum;
      }
  }

  // Σ_k w_k ∂²c_k/∂q_a∂q_b and Σ_k w_k ∂²c_k/∂q_a∂f_(i,c) of the contact term c(q, f) = Σ_i J_i(q)ᵀ f_i
  // (J_i the (x, y) rows of foot i's LOCAL_WORLD_ALIGNED Jacobian, f_i its world (x, y) force), from the
  // feet's 6×nv Jacobians (rows 0–2 linear, 3–5 angular) of one point (row-major in `jac`).
  // For a chain with joint indices increasing outwards and Euclidean coordinates (v = q̇), the point
  // derivatives are ∂²p/∂q_a∂q_b = ω_min(a,b) × J_max(a,b) and ∂³p/∂q_a∂q_b∂q_c = ω_s1 × (ω_s2 × J_s3) with
  // (s1 ≤ s2 ≤ s3) = sorted(a, b, c) (src/tripod_opt/model/native.py has the derivation), so
  // ∂²c_k/∂q_a∂q_b = Σ_i (f_i × ω_s1)·(ω_s2 × J_s3), s = sorted(k, a, b), and ∂²c_k/∂q_a∂f_ic = (ω_min × J_max)_c.
  void weighted_contact(const double * jac, const double * f, const double * w, Eigen::Index nv, int n_feet,
                        double * out_qq, double * out_qf)
  {
    using V3 = Eigen::Vector3d;
    auto lin = [&](int i, Eigen::Index col) { return V3(jac[(i * 6 + 0) * nv + col], jac[(i * 6 + 1) * nv + col],
                                                        jac[(i * 6 + 2) * nv + col]); };
    auto ang = [&](int i, Eigen::Index col) { return V3(jac[(i * 6 + 3) * nv + col], jac[(i * 6 + 4) * nv + col],
                                                        jac[(i * 6 + 5) * nv + col]); };
    std::fill(out_qq, out_qq + nv * nv, 0.0);
    std::fill(out_qf, out_qf + nv * 2 * n_feet, 0.0);
    thread_local std::vector<V3> turned, inner; // f_i × ω_x; ω_y × J_z (y ≤ z)
    thread_local std::vector<Eigen::Index> active;
    turned.resize(static_cast<std::size_t>(nv));
    inner.resize(static_cast<std::size_t>(nv * nv));
    for (int i = 0; i < n_feet; ++i)
    {
      // A joint that does not support foot i has a zero Jacobian column, and every product above that
      // holds it is zero: only the supporting joints (the base's and the leg's, 5 of 9) are summed over.
      active.clear();
      for (Eigen::Index x = 0; x < nv; ++x)
        if (lin(i, x).squaredNorm() + ang(i, x).squaredNorm() > 0.0)
          active.push_back(x);
      const V3 force(f[2 * i], f[2 * i + 1], 0.0);
      for (const Eigen::Index x : active)
        turned[static_cast<std::size_t>(x)] = force.cross(ang(i, x));
      for (std::size_t iy = 0; iy < active.size(); ++iy)
        for (std::size_t iz = iy; iz < active.size(); ++iz)
          inner[static_cast<std::size_t>(active[iy] * nv + active[iz])] = ang(i, active[iy]).cross(lin(i, active[iz]));
      auto term = [&](Eigen::Index k, Eigen::Index a, Eigen::Index b) { // a ≤ b; (s1 ≤ s2 ≤ s3) = sorted(k, a, b)
        const Eigen::Index s1 = std::min(k, a), s3 = std::max(k, b), s2 = k + a + b - s1 - s3;
        return turned[static_cast<std::size_t>(s1)].dot(inner[static_cast<std::size_t>(s2 * nv + s3)]);
      };
      for (std::size_t ia = 0; ia < active.size(); ++ia)
        for (std::size_t ib = ia; ib < active.size(); ++ib)
        {
          const Eigen::Index a = active[ia], b = active[ib];
          double sum = 0.0;
          for (const Eigen::Index k : active)
            sum += w[k] * term(k, a, b);
          out_qq[a * nv + b] += sum;
          if (a != b)
            out_qq[b * nv + a] += sum;
        }
      for (const Eigen::Index a : active)
        for (int c = 0; c < 2; ++c)
        {
          double sum = 0.0;
          for (const Eigen::Index k : active)
            sum += w[k] * inner[static_cast<std::size_t>(std::min(k, a) * nv + std::max(k, a))](c);
          out_qf[a * 2 * n_feet + 2 * i + c] = sum;
        }
    }
  }
} // namespace

namespace
{
  // One state of `rnea2_contact_forward` (its comment has the model): state p of the arrays, on `h` with `w`.
  void contact_forward_point(const Handle & h, Worker & w, Eigen::Index p, const double * q, const double * v,
                             const double * u, const double * stance, const double * targets, double omega,
                             double zeta, double * acc, double * forces)
  {
    const Eigen::Index nq = h.model.nq, nv = h.model.nv;
    const int n_frames = static_cast<int>(h.frames.size());
    pinocchio::Data & data = w.data;
    const Eigen::VectorXd zero = Eigen::VectorXd::Zero(nv);
    const ConstVec qp(q + p * nq, nq), vp(v + p * nv, nv);
    std::vector<int> pinned;
    for (int i = 0; i < n_frames; ++i)
      if (stance[p * n_frames + i] != 0.0)
        pinned.push_back(i);
    const Eigen::Index n = 2 * static_cast<Eigen::Index>(pinned.size());
    Eigen::MatrixXd kkt = Eigen::MatrixXd::Zero(nv + n, nv + n);
    Eigen::VectorXd rhs(nv + n);
    pinocchio::crba(h.model, data, qp);
    symmetrise(data.M);
    kkt.topLeftCorner(nv, nv) = data.M;
    rhs.head(nv) = ConstVec(u + p * nv, nv) - pinocchio::rnea(h.model, data, qp, vp, zero);
    pinocchio::forwardKinematics(h.model, data, qp, vp, zero);
    pinocchio::computeJointJacobians(h.model, data, qp);
    pinocchio::updateFramePlacements(h.model, data);
    for (std::size_t k = 0; k < pinned.size(); ++k)
    {
      const int i = pinned[k];
      const pinocchio::FrameIndex frame = h.frames[static_cast<std::size_t>(i)];
      w.frame_jacobian.setZero();
      pinocchio::getFrameJacobian(h.model, data, frame, pinocchio::LOCAL_WORLD_ALIGNED, w.frame_jacobian);
      const Eigen::Index row = nv + 2 * static_cast<Eigen::Index>(k);
      kkt.block(row, 0, 2, nv) = w.frame_jacobian.topRows(2);
      kkt.block(0, row, nv, 2) = w.frame_jacobian.topRows(2).transpose();
      const Eigen::Vector2d gamma = pinocchio::getFrameClassicalAcceleration(
        h.model, data, frame, pinocchio::LOCAL_WORLD_ALIGNED).linear().head<2>();
      const Eigen::Vector2d c = data.oMf[frame].translation().head<2>()
                                - Eigen::Vector2d(targets[(p * n_frames + i) * 2], targets[(p * n_frames + i) * 2 + 1]);
      const Eigen::Vector2d c_dot = w.frame_jacobian.topRows(2) * vp;
      rhs.segment(row, 2) = -gamma - 2.0 * zeta * omega * c_dot - omega * omega * c;
    }
    // a state that left the model's domain (a diverged simulation) gets NaN, and the others go on
    Eigen::FullPivLU<Eigen::MatrixXd> lu(kkt);
    Eigen::VectorXd solution = lu.isInvertible() ? Eigen::VectorXd(lu.solve(rhs))
                                                 : Eigen::VectorXd::Constant(nv + n, std::nan(""));
    Eigen::Map<Eigen::VectorXd>(acc + p * nv, nv) = solution.head(nv);
    std::fill(forces + p * n_frames * 2, forces + (p + 1) * n_frames * 2, 0.0);
    for (std::size_t k = 0; k < pinned.size(); ++k)
      for (int c = 0; c < 2; ++c)
        forces[(p * n_frames + pinned[k]) * 2 + c] = -solution(nv + 2 * static_cast<Eigen::Index>(k) + c);
  }
} // namespace

// The Pinocchio version the library was compiled against: native.py refuses it under another one, since
// the library links that version's libpinocchio and reads models serialised by the Python side's.
RNEA2_API const char * rnea2_pinocchio_version() { return PINOCCHIO_VERSION; }

// A model handle from pin.Model.saveToString() text, or nullptr with the reason in `error`.
// `frame_ids` (n_frames of them) are the frames whose LOCAL_WORLD_ALIGNED Jacobians the entry points return.
RNEA2_API void * rnea2_create(const char * model_text, const int * frame_ids, int n_frames, char * error, int error_size)
{
  try
  {
    auto * handle = new Handle();
    pinocchio::serialization::loadFromString(handle->model, std::string(model_text));
    for (int f = 0; f < n_frames; ++f)
    {
      if (frame_ids[f] < 0 || frame_ids[f] >= static_cast<int>(handle->model.nframes))
      {
        delete handle;
        set_error(error, error_size, "frame id out of range");
        return nullptr;
      }
      handle->frames.push_back(static_cast<pinocchio::FrameIndex>(frame_ids[f]));
    }
    return handle;
  }
  catch (const std::exception & e)
  {
    set_error(error, error_size, e.what());
    return nullptr;
  }
}

RNEA2_API void rnea2_destroy(void * handle)
{
  delete static_cast<Handle *>(handle);
}

// nq, nv, njoints, nframes of the loaded model, to check it against the Python one.
RNEA2_API void rnea2_dims(const void * handle, int * dims)
{
  const pinocchio::Model & model = static_cast<const Handle *>(handle)->model;
  dims[0] = model.nq;
  dims[1] = model.nv;
  dims[2] = model.njoints;
  dims[3] = static_cast<int>(model.nframes);
}

// Every batched entry point below: m points (rows of the row-major (m, nq) / (m, nv) arrays q, v, a),
// outputs row-major per point, the frames' LOCAL_WORLD_ALIGNED Jacobians (m, n_frames, 6, nv) where it
// returns them; the points split over `threads` threads (rnea2_evaluate: this thread only). Each returns 0,
// or 1 with the reason in `error`.

// The four tensors of ComputeRNEASecondOrderDerivatives, each (m, nv, nv, nv) in the layout above
// (∂²τ/∂q∂q, ∂v∂v, ∂q∂v, ∂a∂q), and the frames' Jacobians.
RNEA2_API int rnea2_evaluate(void * handle, int m, const double * q, const double * v, const double * a,
                             double * d2tau_dqdq, double * d2tau_dvdv, double * d2tau_dqdv, double * d2tau_dadq,
                             double * frame_jacobian_out, char * error, int error_size)
{
  const std::array<double *, 4> outs = {d2tau_dqdq, d2tau_dvdv, d2tau_dqdv, d2tau_dadq};
  return over_points(handle, m, 1, error, error_size, [&](const Handle & h, Worker & w, Eigen::Index p) {
    const Tensors tensors = second_order(h, w, State(h.model, q, v, a, p));
    const Eigen::Index n3 = h.model.nv * h.model.nv * h.model.nv;
    for (std::size_t t = 0; t < outs.size(); ++t)
      copy_tensor(*tensors[t], outs[t] + p * n3);
    // the forward pass above filled data.oMi and data.J (world-frame joint Jacobians), all getFrameJacobian reads
    frame_jacobians(h, w, p, frame_jacobian_out);
  });
}

// τ = rnea(q, v, a) (m, nv); ∂τ/∂q, ∂τ/∂v, M = ∂τ/∂a (m, nv, nv), [p][i][j] = ∂τ_i/∂x_j, M symmetric (both
// triangles); and the frames' Jacobians.
RNEA2_API int rnea2_first_order(void * handle, int m, const double * q, const double * v, const double * a,
                                double * tau, double * dtau_dq, double * dtau_dv, double * mass,
                                double * frame_jacobian_out, int threads, char * error, int error_size)
{
  return over_points(handle, m, threads, error, error_size, [&](const Handle & h, Worker & w, Eigen::Index p) {
    const State x(h.model, q, v, a, p);
    Eigen::Map<Eigen::VectorXd>(tau + p * h.model.nv, h.model.nv) = pinocchio::rnea(h.model, w.data, x.q, x.v, x.a);
    w.data.dtau_dq.setZero();
    w.data.dtau_dv.setZero();
    w.data.M.setZero();
    pinocchio::computeRNEADerivatives(h.model, w.data, x.q, x.v, x.a);
    symmetrise(w.data.M);
    store(w.data.dtau_dq, dtau_dq, p);
    store(w.data.dtau_dv, dtau_dv, p);
    store(w.data.M, mass, p);
    // computeRNEADerivatives leaves data.oMi and data.J at q: all getFrameJacobian reads
    frame_jacobians(h, w, p, frame_jacobian_out);
  });
}

// For the feet's Jacobians `frame_jacobian` (m, n_frames, 6, nv) as rnea2_weighted returns them, forces f
// (m, 2·n_frames) and weights w (m, nv): Σ_k w_k ∂²c_k of the contact term c = Σ_i J_iᵀ f_i (see
// weighted_contact): the (q, q) block (m, nv, nv) and the (q, f) block (m, nv, 2·n_frames).
RNEA2_API int rnea2_weighted_contact(void * handle, int m, const double * frame_jacobian, const double * f,
                                     const double * weights, double * c_qq, double * c_qf, int threads, char * error,
                                     int error_size)
{
  return over_points(handle, m, threads, error, error_size, [&](const Handle & h, Worker &, Eigen::Index p) {
    const Eigen::Index nv = h.model.nv;
    const int n_feet = static_cast<int>(h.frames.size());
    weighted_contact(frame_jacobian + p * n_feet * 6 * nv, f + p * 2 * n_feet, weights + p * nv, nv, n_feet,
                     c_qq + p * nv * nv, c_qf + p * nv * 2 * n_feet);
  });
}

// With weights w (m, nv): the weighted second derivatives of RNEA, W_qq[j][k] = Σ_i w_i ∂²τ_i/∂q_j∂q_k,
// W_vv (v, v), W_qv[j][k] (q_j, v_k), W_aq[j][k] (a_j, q_k), each (m, nv, nv) — the contraction
// Σ_i w_i T(i, j, k) of the tensors of rnea2_evaluate — and the frames' Jacobians.
RNEA2_API int rnea2_weighted(void * handle, int m, const double * q, const double * v, const double * a,
                             const double * weights, double * w_qq, double * w_vv, double * w_qv, double * w_aq,
                             double * frame_jacobian_out, int threads, char * error, int error_size)
{
  const std::array<double *, 4> outs = {w_qq, w_vv, w_qv, w_aq};
  return over_points(handle, m, threads, error, error_size, [&](const Handle & h, Worker & w, Eigen::Index p) {
    const Tensors tensors = second_order(h, w, State(h.model, q, v, a, p));
    const Eigen::Index nv = h.model.nv;
    for (std::size_t t = 0; t < outs.size(); ++t)
      contract_tensor(*tensors[t], weights + p * nv, outs[t] + p * nv * nv);
    frame_jacobians(h, w, p, frame_jacobian_out);
  });
}

// Constrained forward dynamics of m states with some feet pinned on the wall plane, for the forward
// simulation (src/tripod_opt/checks/simulate.py has the model): per state, with M = crba(q), h = rnea(q, v, 0),
// J_c the (x, y) rows of the stance feet's LOCAL_WORLD_ALIGNED Jacobians, γ = J̇_c v their classical
// acceleration at a = 0, c the feet's (x, y) minus their targets and ċ = J_c v, solve
//   [[M, J_cᵀ], [J_c, 0]] [a; −λ] = [u − h; −γ − 2ζω ċ − ω² c]
// for the acceleration a (m, nv) and the forces λ (m, n_frames, 2) of the wall on the feet (zero for a
// foot not in stance). `u` (m, nv) is the generalised force (joint torques, zero on the base); `stance`
// (m, n_frames) holds 1 for a pinned foot, `targets` (m, n_frames, 2) where it is pinned; `gains` (2,) are
// ω [rad/s] and ζ. A singular system (a state off the model's domain) gives NaN for that state.
RNEA2_API int rnea2_contact_forward(void * handle, int m, const double * q, const double * v, const double * u,
                                    const double * stance, const double * targets, const double * gains, double * acc,
                                    double * forces, int threads, char * error, int error_size)
{
  return over_points(handle, m, threads, error, error_size, [&](const Handle & h, Worker & w, Eigen::Index p) {
    contact_forward_point(h, w, p, q, v, u, stance, targets, gains[0], gains[1], acc, forces);
  });
}

// `rnea2_contact_forward` with a model per state: state p is evaluated on `handles[p]` (all of the same nq, nv
// and feet), in this thread. For a batch of robots that differ (the execution's model-error samples): one call
// per integration stage instead of one per robot. Returns 0, or 1 with the reason.
RNEA2_API int rnea2_contact_forward_models(
  void * const * handles,
  int m,
  const double * q,
  const double * v,
  const double * u,
  const double * stance,
  const double * targets,
  const double * gains,  // (2,): ω [rad/s], ζ
  double * acc,
  double * forces,
  char * error,
  int error_size)
{
  try
  {
    for (Eigen::Index p = 0; p < m; ++p)
    {
      const Handle & h = *static_cast<const Handle *>(handles[p]);
      std::unique_lock<std::mutex> lock(h.pool_mutex);
      if (h.pool.empty())
        h.pool.emplace_back(h.model);
      contact_forward_point(h, h.pool.front(), p, q, v, u, stance, targets, gains[0], gains[1], acc, forces);
    }
    return 0;
  }
  catch (const std::exception & e)
  {
    set_error(error, error_size, e.what());
    return 1;
  }
}

// τ = rnea(q, v, a) (m, nv) and the frames' Jacobians.
RNEA2_API int rnea2_inverse(void * handle, int m, const double * q, const double * v, const double * a, double * tau,
                            double * frame_jacobian_out, int threads, char * error, int error_size)
{
  return over_points(handle, m, threads, error, error_size, [&](const Handle & h, Worker & w, Eigen::Index p) {
    const State x(h.model, q, v, a, p);
    Eigen::Map<Eigen::VectorXd>(tau + p * h.model.nv, h.model.nv) = pinocchio::rnea(h.model, w.data, x.q, x.v, x.a);
    pinocchio::computeJointJacobians(h.model, w.data, x.q);
    frame_jacobians(h, w, p, frame_jacobian_out);
  });
}
