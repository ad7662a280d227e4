// Pinocchio side of the side-by-side comparison (see README.md beside this file).
//
// Builds the same planar mechanisms as `planar_multibody::models` (revolute-z chains, the
// sagittal biped, the triple pendulum) in Pinocchio with every joint axis along z and the
// mechanism in the x-y plane, gravity (0, -9.81, 0), and times forward kinematics, CRBA (with
// the symmetrisation of its upper triangle), RNEA, ABA, H + Cholesky forward dynamics and the
// centre of mass on the same cycled pseudo-random states as `ours.rs` (the same splitmix64
// stream, drawn in the same order). Model and Data are built outside the timed loops.
//
// Modes:
//   pinocchio_compare time [rounds]  -> lines `RESULT,pinocchio,<algo>,<mech>,<median_ns>,<min_ns>`
//   pinocchio_compare check          -> lines `CHECK,pinocchio,<mech>,<what>,v0 v1 ...` (H, tau)
//   pinocchio_compare memory         -> lines `MEMORY,pinocchio,<mech>,<nbodies>,<sizeof>,<heap>`
//
// Built header-only (no PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION) with -O3 -march=native, so
// every algorithm is instantiated and optimised in this translation unit for this machine.

#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/algorithm/rnea-derivatives.hpp>
#include <pinocchio/algorithm/aba-derivatives.hpp>
#include <pinocchio/algorithm/center-of-mass.hpp>
#include <pinocchio/algorithm/cholesky.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/multibody.hpp>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <string>
#include <vector>

#include <malloc.h>

// ---------------------------------------------------------------------------------------------
// Heap accounting for the memory table: malloc and friends are interposed (this executable's
// definitions win over libc's for every caller, Eigen's and libstdc++'s operator new included)
// and count the bytes requested while `g_counting` is set.
extern "C" {
void * __libc_malloc(size_t);
void * __libc_calloc(size_t, size_t);
void * __libc_realloc(void *, size_t);
void * __libc_memalign(size_t, size_t);
void __libc_free(void *);
}
static bool g_counting = false;
static size_t g_bytes = 0;
static size_t g_allocs = 0;
static inline void count(size_t n)
{
  if (g_counting)
  {
    g_bytes += n;
    g_allocs += 1;
  }
}
extern "C" void * malloc(size_t n)
{
  count(n);
  return __libc_malloc(n);
}
extern "C" void * calloc(size_t a, size_t b)
{
  count(a * b);
  return __libc_calloc(a, b);
}
extern "C" void * realloc(void * p, size_t n)
{
  count(n);
  return __libc_realloc(p, n);
}
extern "C" void free(void * p)
{
  __libc_free(p);
}
extern "C" void * memalign(size_t a, size_t n)
{
  count(n);
  return __libc_memalign(a, n);
}
extern "C" void * aligned_alloc(size_t a, size_t n)
{
  count(n);
  return __libc_memalign(a, n);
}
extern "C" int posix_memalign(void ** out, size_t a, size_t n)
{
  count(n);
  *out = __libc_memalign(a, n);
  return *out ? 0 : 12;
}

using pinocchio::Data;
using pinocchio::Inertia;
using pinocchio::Model;
using pinocchio::SE3;
using Eigen::Matrix3d;
using Eigen::MatrixXd;
using Eigen::Vector3d;
using Eigen::VectorXd;

// ---------------------------------------------------------------------------------------------
// Mechanisms (the same as crates/multibody/src/models.rs)

static Inertia planar_inertia(double m, double cx, double cy, double i_com)
{
  // Only Izz acts in planar motion about z; Ixx and Iyy are set equal to it so that the
  // inertia is physically valid.
  Matrix3d i = Matrix3d::Identity() * i_com;
  return Inertia(m, Vector3d(cx, cy, 0.0), i);
}

static SE3 at(double x, double y)
{
  return SE3(Matrix3d::Identity(), Vector3d(x, y, 0.0));
}

static void planar_gravity(Model & model)
{
  model.gravity.linear(Vector3d(0.0, -9.81, 0.0));
  model.gravity.angular(Vector3d::Zero());
}

// models::revolute_chain(n)
static Model revolute_chain(int n)
{
  Model model;
  planar_gravity(model);
  pinocchio::JointIndex parent = 0;
  for (int k = 0; k < n; ++k)
  {
    const double x = k == 0 ? 0.0 : 0.3;
    parent = model.addJoint(
      parent, pinocchio::JointModelRZ(), at(x, 0.0), "j" + std::to_string(k + 1));
    model.appendBodyToJoint(parent, planar_inertia(1.0, 0.15, 0.0, 0.01));
  }
  return model;
}

// models::triple_pendulum(): upright chain, links along +y, point masses at the far ends.
static Model triple_pendulum()
{
  Model model;
  planar_gravity(model);
  const double len[3] = {0.2, 0.25, 0.35};
  const double mass[3] = {0.7, 0.5, 0.3};
  pinocchio::JointIndex parent = 0;
  double prev = 0.0;
  for (int k = 0; k < 3; ++k)
  {
    parent = model.addJoint(
      parent, pinocchio::JointModelRZ(), at(0.0, prev), "q" + std::to_string(k + 1));
    model.appendBodyToJoint(
      parent, Inertia(mass[k], Vector3d(0.0, len[k], 0.0), Matrix3d::Zero()));
    prev = len[k];
  }
  return model;
}

// models::sagittal_biped(): floating torso as prismatic x, prismatic y (massless intermediate
// bodies) and revolute z; per side hip/knee/ankle then shoulder/elbow, in our body order.
static Model sagittal_biped()
{
  Model model;
  planar_gravity(model);
  auto tx = model.addJoint(0, pinocchio::JointModelPX(), SE3::Identity(), "torso_x");
  auto ty = model.addJoint(tx, pinocchio::JointModelPY(), SE3::Identity(), "torso_y");
  auto torso = model.addJoint(ty, pinocchio::JointModelRZ(), SE3::Identity(), "torso_theta");
  model.appendBodyToJoint(torso, planar_inertia(10.0, 0.0, 0.25, 0.3));
  for (const char * side : {"left", "right"})
  {
    const std::string s(side);
    auto hip = model.addJoint(torso, pinocchio::JointModelRZ(), SE3::Identity(), s + "_hip");
    model.appendBodyToJoint(hip, planar_inertia(3.0, 0.0, -0.2, 0.04));
    auto knee = model.addJoint(hip, pinocchio::JointModelRZ(), at(0.0, -0.4), s + "_knee");
    model.appendBodyToJoint(knee, planar_inertia(2.0, 0.0, -0.2, 0.03));
    auto ankle = model.addJoint(knee, pinocchio::JointModelRZ(), at(0.0, -0.4), s + "_ankle");
    model.appendBodyToJoint(ankle, planar_inertia(0.8, 0.05, -0.03, 0.004));
    auto shoulder =
      model.addJoint(torso, pinocchio::JointModelRZ(), at(0.0, 0.5), s + "_shoulder");
    model.appendBodyToJoint(shoulder, planar_inertia(1.5, 0.0, -0.15, 0.01));
    auto elbow = model.addJoint(shoulder, pinocchio::JointModelRZ(), at(0.0, -0.3), s + "_elbow");
    model.appendBodyToJoint(elbow, planar_inertia(1.0, 0.0, -0.15, 0.008));
  }
  return model;
}

struct Mech
{
  std::string name;
  Model model;
};

static std::vector<Mech> mechanisms()
{
  std::vector<Mech> m;
  for (int n : {3, 6, 12, 24, 48})
    m.push_back({"chain" + std::to_string(n), revolute_chain(n)});
  m.push_back({"biped", sagittal_biped()});
  m.push_back({"triple", triple_pendulum()});
  return m;
}

// ---------------------------------------------------------------------------------------------
// States: splitmix64, the same stream and order as ours.rs.

struct SplitMix
{
  uint64_t s;
  uint64_t next()
  {
    s += 0x9E3779B97F4A7C15ull;
    uint64_t z = s;
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  // uniform in [-1, 1)
  double uniform()
  {
    return double(next() >> 11) * (1.0 / 9007199254740992.0) * 2.0 - 1.0;
  }
};

constexpr int K = 32; // states cycled in every timed loop (a power of two)
constexpr double PI = 3.14159265358979323846;

struct States
{
  std::vector<VectorXd> q, qd, qdd, tau;
};

static States make_states(int n)
{
  SplitMix rng{0x5EED0000ull + uint64_t(n)};
  States st;
  for (int k = 0; k < K; ++k)
  {
    VectorXd q(n), qd(n), qdd(n), tau(n);
    for (int i = 0; i < n; ++i)
      q[i] = PI * rng.uniform();
    for (int i = 0; i < n; ++i)
      qd[i] = rng.uniform();
    for (int i = 0; i < n; ++i)
      qdd[i] = rng.uniform();
    for (int i = 0; i < n; ++i)
      tau[i] = rng.uniform();
    st.q.push_back(q);
    st.qd.push_back(qd);
    st.qdd.push_back(qdd);
    st.tau.push_back(tau);
  }
  return st;
}

// ---------------------------------------------------------------------------------------------
// Timing: batches of `iters` calls (calibrated so that one batch takes >= 200 us), `BATCHES`
// batches; per-call time of each batch; report the median and the minimum over batches.

template<class T>
static inline void escape(T const & value)
{
  asm volatile("" : : "r,m"(value) : "memory");
}

using Clock = std::chrono::steady_clock;

struct Timing
{
  double median_ns, min_ns;
};

constexpr int BATCHES = 41;

template<class F>
static Timing measure(F && f)
{
  size_t iters = 1;
  for (;;)
  {
    auto t0 = Clock::now();
    for (size_t i = 0; i < iters; ++i)
      f(i & (K - 1));
    double dt = std::chrono::duration<double, std::nano>(Clock::now() - t0).count();
    if (dt >= 2.0e5)
      break;
    iters *= 2;
  }
  std::vector<double> per_call;
  for (int b = 0; b < BATCHES; ++b)
  {
    auto t0 = Clock::now();
    for (size_t i = 0; i < iters; ++i)
      f(i & (K - 1));
    double dt = std::chrono::duration<double, std::nano>(Clock::now() - t0).count();
    per_call.push_back(dt / double(iters));
  }
  std::sort(per_call.begin(), per_call.end());
  return {per_call[BATCHES / 2], per_call[0]};
}

static void report(const char * algo, const std::string & mech, Timing t)
{
  std::printf("RESULT,pinocchio,%s,%s,%.2f,%.2f\n", algo, mech.c_str(), t.median_ns, t.min_ns);
  std::fflush(stdout);
}

static void symmetrise(MatrixXd & m)
{
  m.triangularView<Eigen::StrictlyLower>() = m.transpose().triangularView<Eigen::StrictlyLower>();
}

static void time_all(const std::vector<Mech> & mechs, const std::string & only)
{
  for (const Mech & mech : mechs)
  {
    const Model & model = mech.model;
    Data data(model);
    const States st = make_states(model.nv);
    VectorXd rhs(model.nv);
    auto want = [&](const char * a) { return only.empty() || only == a; };

    if (want("fk"))
      report("fk", mech.name, measure([&](size_t k) {
               pinocchio::forwardKinematics(model, data, st.q[k]);
               escape(data.oMi.back());
             }));
    if (want("crba"))
      report("crba", mech.name, measure([&](size_t k) {
               pinocchio::crba(model, data, st.q[k]);
               symmetrise(data.M);
               escape(data.M.data()[0]);
             }));
    if (want("rnea"))
      report("rnea", mech.name, measure([&](size_t k) {
               pinocchio::rnea(model, data, st.q[k], st.qd[k], st.qdd[k]);
               escape(data.tau[0]);
             }));
    if (want("aba"))
      report("aba", mech.name, measure([&](size_t k) {
               pinocchio::aba(model, data, st.q[k], st.qd[k], st.tau[k]);
               escape(data.ddq[0]);
             }));
    if (want("rnea_deriv"))
      report("rnea_deriv", mech.name, measure([&](size_t k) {
               // d tau / d q, d tau / d v (and M, which Pinocchio's derivatives also fill)
               pinocchio::computeRNEADerivatives(model, data, st.q[k], st.qd[k], st.qdd[k]);
               escape(data.dtau_dq.data()[0]);
             }));
    if (want("aba_deriv"))
      report("aba_deriv", mech.name, measure([&](size_t k) {
               // d qdd / d q, d qdd / d v and M^-1
               pinocchio::computeABADerivatives(model, data, st.q[k], st.qd[k], st.tau[k]);
               escape(data.ddq_dq.data()[0]);
             }));
    if (want("fd_chol"))
      report("fd_chol", mech.name, measure([&](size_t k) {
               // H (upper triangle) and C, then Pinocchio's tree-sparse Cholesky and solve
               pinocchio::crba(model, data, st.q[k]);
               pinocchio::nonLinearEffects(model, data, st.q[k], st.qd[k]);
               pinocchio::cholesky::decompose(model, data);
               rhs = st.tau[k] - data.nle;
               pinocchio::cholesky::solve(model, data, rhs);
               escape(rhs[0]);
             }));
    if (want("com"))
      report("com", mech.name, measure([&](size_t k) {
               // total centre of mass only (no subtree centres), like ours
               pinocchio::centerOfMass(model, data, st.q[k], false);
               escape(data.com[0][0]);
             }));
    if (want("sincos") || want("sincos_libm"))
    {
      // Pinocchio's SINCOS is the C library's sincos: one measurement for both rows
      const Timing t = measure([&](size_t k) {
               // the floor: one sine and cosine per joint angle (Pinocchio's SINCOS)
               double acc = 0.0;
               const VectorXd & q = st.q[k];
               escape(q.data()[0]);
               for (Eigen::Index i = 0; i < q.size(); ++i)
               {
                 double s, c;
                 pinocchio::SINCOS(q[i], &s, &c);
                 acc += s + c;
               }
               escape(acc);
             });
      report("sincos", mech.name, t);
      report("sincos_libm", mech.name, t);
    }
  }
}

// The shared check state: q_i = 0.1 (i + 1) - 0.3 i^2 / n, qd_i = 0.5 - 0.07 i, qdd_i = 0.2 + 0.03 i
static void check_state(int n, VectorXd & q, VectorXd & qd, VectorXd & qdd)
{
  q.resize(n);
  qd.resize(n);
  qdd.resize(n);
  for (int i = 0; i < n; ++i)
  {
    q[i] = 0.1 * (i + 1) - 0.3 * i * i / double(n);
    qd[i] = 0.5 - 0.07 * i;
    qdd[i] = 0.2 + 0.03 * i;
  }
}

static void print_vec(const std::string & mech, const char * what, const double * v, int len)
{
  std::printf("CHECK,pinocchio,%s,%s,", mech.c_str(), what);
  for (int i = 0; i < len; ++i)
    std::printf(i ? " %.17g" : "%.17g", v[i]);
  std::printf("\n");
}

static void check_all(const std::vector<Mech> & mechs)
{
  for (const Mech & mech : mechs)
  {
    const Model & model = mech.model;
    Data data(model);
    VectorXd q, qd, qdd;
    check_state(model.nv, q, qd, qdd);
    pinocchio::crba(model, data, q);
    symmetrise(data.M);
    MatrixXd h = data.M; // column-major, symmetric
    print_vec(mech.name, "H", h.data(), int(h.size()));
    pinocchio::rnea(model, data, q, qd, qdd);
    print_vec(mech.name, "tau", data.tau.data(), model.nv);
    pinocchio::aba(model, data, q, qd, data.tau);
    print_vec(mech.name, "qdd_from_tau", data.ddq.data(), model.nv);
  }
}

static void memory_all(const std::vector<Mech> & mechs)
{
  for (const Mech & mech : mechs)
  {
    g_bytes = 0;
    g_allocs = 0;
    g_counting = true;
    Data * data = new Data(mech.model);
    g_counting = false;
    // the `new` above counted sizeof(Data) itself: report it apart
    const size_t heap = g_bytes - sizeof(Data);
    std::printf(
      "MEMORY,pinocchio,%s,%d,%zu,%zu,%zu\n", mech.name.c_str(), int(mech.model.njoints - 1),
      sizeof(Data), heap, g_allocs - 1);
    delete data;
  }
}

int main(int argc, char ** argv)
{
  const std::string mode = argc > 1 ? argv[1] : "time";
  const std::vector<Mech> mechs = mechanisms();
  if (mode == "time")
  {
    const int rounds = argc > 2 ? std::atoi(argv[2]) : 1;
    const std::string only = argc > 3 ? argv[3] : "";
    for (int r = 0; r < rounds; ++r)
      time_all(mechs, only);
  }
  else if (mode == "check")
    check_all(mechs);
  else if (mode == "memory")
    memory_all(mechs);
  else
  {
    std::fprintf(stderr, "usage: %s time [rounds [algo]] | check | memory\n", argv[0]);
    return 2;
  }
  return 0;
}
