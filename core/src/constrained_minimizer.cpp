#include "constrained_minimizer.hpp"

#include <Eigen/Dense>
#include <cmath>
#include <limits>

namespace safehull::detail {

using Eigen::Matrix3d;
using Eigen::Vector3d;

// A constraint counts as violated only beyond rounding noise of its own evaluation.
static double violation_tolerance(const HalfSpace& h, const Vector3d& x) {
  return 1e-12 * (std::abs(h.e) + h.c.norm() * x.norm()) + 1e-300;
}

// Step directions for adding constraint p to the active set: z moves the primal point within the
// face of the active constraints, r tells how their multipliers change. Fixed small sizes, solved
// directly: this runs for every edge evaluation. gcp = Gi cp and gn[j] = Gi active_c[j] come from
// the caller, which keeps them with the active set: cp stays the same through a constraint's
// inner iterations and an active normal through its whole stay, so each is multiplied once.
static void step_directions(const Vector3d* active_c, const Vector3d* gn, int k, const Vector3d& cp,
                            const Vector3d& gcp, Vector3d& z, double r[3]) {
  if (k == 0) {
    z = gcp;
    return;
  }
  if (k == 1) {
    r[0] = gn[0].dot(cp) / active_c[0].dot(gn[0]);
    z = gcp - gn[0] * r[0];
  } else if (k == 2) {
    const double m00 = active_c[0].dot(gn[0]), m01 = active_c[0].dot(gn[1]),
                 m11 = active_c[1].dot(gn[1]);
    const double b0 = gn[0].dot(cp), b1 = gn[1].dot(cp);
    const double det = m00 * m11 - m01 * m01;
    r[0] = (m11 * b0 - m01 * b1) / det;
    r[1] = (m00 * b1 - m01 * b0) / det;
    z = gcp - gn[0] * r[0] - gn[1] * r[1];
  } else {
    Matrix3d M;
    Vector3d b;
    for (int i = 0; i < 3; ++i) {
      b[i] = gn[i].dot(cp);
      for (int j = 0; j < 3; ++j) M(i, j) = active_c[i].dot(gn[j]);
    }
    const Vector3d rv = M.inverse() * b;
    for (int j = 0; j < 3; ++j) r[j] = rv[j];
    z = gcp - gn[0] * r[0] - gn[1] * r[1] - gn[2] * r[2];
  }
}

// Solves M y = b in place for a symmetric positive definite K x K matrix by Cholesky, written out:
// Eigen's pivoting LDLT took a tenth of the minimiser's work. False when M is not numerically
// positive definite (the caller then falls back to the LDLT).
template <int K>
static bool cholesky_solve(const Eigen::Matrix<double, K, K>& M, Eigen::Matrix<double, K, 1>& b) {
  double L[K][K] = {};
  for (int i = 0; i < K; ++i)
    for (int j = 0; j <= i; ++j) {
      double s = M(i, j);
      for (int k = 0; k < j; ++k) s -= L[i][k] * L[j][k];
      if (i == j) {
        if (!(s > 0)) return false;
        L[i][i] = std::sqrt(s);
      } else {
        L[i][j] = s / L[j][j];
      }
    }
  for (int i = 0; i < K; ++i) {
    for (int k = 0; k < i; ++k) b[i] -= L[i][k] * b[k];
    b[i] /= L[i][i];
  }
  for (int i = K - 1; i >= 0; --i) {
    for (int k = i + 1; k < K; ++k) b[i] -= L[k][i] * b[k];
    b[i] /= L[i][i];
  }
  return true;
}

// The minimum on the intersection of the K active planes: the active set's KKT system, solved
// once in fixed size.
template <int K>
static Vector3d polish(const Matrix3d& Gi, const Vector3d& g, const Vector3d* active_c,
                       const int* active, const std::vector<HalfSpace>& constraints) {
  Eigen::Matrix<double, 3, K> N;
  Eigen::Matrix<double, K, 1> e;
  for (int j = 0; j < K; ++j) N.col(j) = active_c[j], e[j] = constraints[active[j]].e;
  const Vector3d x0 = Gi * g;
  const Eigen::Matrix<double, 3, K> GiN = Gi * N;
  const Eigen::Matrix<double, K, K> M = N.transpose() * GiN;
  Eigen::Matrix<double, K, 1> lambda = e - N.transpose() * x0;
  if (!cholesky_solve<K>(M, lambda)) lambda = M.ldlt().solve(e - N.transpose() * x0);
  return x0 + GiN * lambda;
}

// The multipliers of the K active planes' equality-constrained minimum (see polish), when the
// planes are independent and every multiplier is positive.
template <int K>
static bool positive_multipliers(const Matrix3d& Gi, const Vector3d& x0, const Vector3d* active_c,
                                 const int* active, const std::vector<HalfSpace>& constraints,
                                 Vector3d& x, double* u) {
  Eigen::Matrix<double, 3, K> N;
  Eigen::Matrix<double, K, 1> lambda;
  for (int j = 0; j < K; ++j) N.col(j) = active_c[j], lambda[j] = constraints[active[j]].e;
  const Eigen::Matrix<double, 3, K> GiN = Gi * N;
  lambda -= N.transpose() * x0;
  if (!cholesky_solve<K>(Eigen::Matrix<double, K, K>(N.transpose() * GiN), lambda)) return false;
  for (int j = 0; j < K; ++j)
    if (!(lambda[j] > 0)) return false;
  x = x0 + GiN * lambda;
  for (int j = 0; j < K; ++j) u[j] = lambda[j];
  return x.allFinite();
}

// The first of the most violated constraints (the lowest c.x - e among those violated beyond
// their tolerance), or -1. First the lowest slack of all, by selects: which constraint is lowest
// is unpredictable, and a branch a constraint mispredicted often. That one decides unless it is
// within its tolerance while below zero (rare); then the full scan. (When the lowest is
// violated it is the answer: no earlier constraint reaches its slack, violated or not.)
static int most_violated(const std::vector<HalfSpace>& constraints, const Vector3d& x) {
  const int n = int(constraints.size());
  int lowest = -1;
  double low = 0.0;
  for (int i = 0; i < n; ++i) {
    const double s = constraints[i].c.dot(x) - constraints[i].e;
    const bool lower = s < low;
    lowest = lower ? i : lowest;
    low = lower ? s : low;
  }
  if (lowest < 0 || low < -violation_tolerance(constraints[lowest], x)) return lowest;
  int p = -1;
  double worst = 0.0;
  for (int i = 0; i < n; ++i) {
    const double s = constraints[i].c.dot(x) - constraints[i].e;
    // worst <= 0: the tolerance (two square roots) is only needed for a violated constraint.
    if (s < worst && s < -violation_tolerance(constraints[i], x)) {
      worst = s;
      p = i;
    }
  }
  return p;
}

static MinimizerResult dual_active_set(const Matrix3d& G, const Vector3d& g,
                                       const std::vector<HalfSpace>& constraints,
                                       const int* start) {
  const Matrix3d Gi = G.inverse();
  Vector3d x = Gi * g;
  int active[3];
  Vector3d active_c[3], gn[3];  // the active normals, and Gi times each
  double u[3];
  int k = 0;
  const int n = int(constraints.size());
  // The polish is the warm start's own solve as long as the active set stays as it started.
  bool moved = true;
  if (start) {
    for (int j = 0; j < 3; ++j) {
      const int p = start[j];
      if (p < 0 || p >= n) continue;
      bool repeated = false;
      for (int i = 0; i < k; ++i) repeated |= active[i] == p;
      if (repeated) continue;
      active[k] = p;
      active_c[k] = constraints[p].c;
      ++k;
    }
    Vector3d xs;
    const bool ok = k == 1   ? positive_multipliers<1>(Gi, x, active_c, active, constraints, xs, u)
                    : k == 2 ? positive_multipliers<2>(Gi, x, active_c, active, constraints, xs, u)
                    : k == 3 ? positive_multipliers<3>(Gi, x, active_c, active, constraints, xs, u)
                             : false;
    if (ok) {
      x = xs;
      moved = false;
      for (int j = 0; j < k; ++j) gn[j] = Gi * active_c[j];
    } else {
      k = 0;
    }
  }
  auto drop = [&](int l) {
    for (int j = l; j + 1 < k; ++j) {
      active[j] = active[j + 1];
      active_c[j] = active_c[j + 1];
      gn[j] = gn[j + 1];
      u[j] = u[j + 1];
    }
    --k;
    moved = true;
  };
  // Each outer iteration makes one more constraint active with a strictly larger dual objective,
  // so the loop is finite; the cap only guards against cycling through rounding.
  for (int iter = 0; iter < 8 * n + 16; ++iter) {
    const int p = most_violated(constraints, x);
    if (p < 0) {
      // The steps accumulate rounding along flat directions (cond(G) is large): land exactly on
      // the active planes by solving the active set's KKT system once, if that stays feasible up
      // to 1e-9 relative (callers keep a clearance far above that).
      if (k > 0 && moved) {
        const Vector3d polished = k == 1   ? polish<1>(Gi, g, active_c, active, constraints)
                                  : k == 2 ? polish<2>(Gi, g, active_c, active, constraints)
                                           : polish<3>(Gi, g, active_c, active, constraints);
        bool feasible = polished.allFinite();
        for (int i = 0; feasible && i < n; ++i) {
          // The tolerance (two square roots) only for a constraint that is not plainly met.
          const double s = constraints[i].c.dot(polished) - constraints[i].e;
          if (s < 0 && s < -1000 * violation_tolerance(constraints[i], polished)) feasible = false;
        }
        if (feasible) x = polished;
      }
      MinimizerResult result{true, x, {-1, -1, -1}};
      for (int j = 0; j < k; ++j) result.active[j] = active[j];
      return result;
    }
    const Vector3d& cp = constraints[p].c;
    const Vector3d gcp = Gi * cp;
    const double cp_norm = cp.dot(gcp);
    double up = 0.0;
    for (int inner = 0; inner < 16; ++inner) {
      Vector3d z;
      double r[3] = {0, 0, 0};
      step_directions(active_c, gn, k, cp, gcp, z, r);
      double t2 = std::numeric_limits<double>::infinity();
      int l = -1;
      for (int j = 0; j < k; ++j)
        if (r[j] > 0 && u[j] / r[j] < t2) t2 = u[j] / r[j], l = j;
      const double zc = z.dot(cp);
      if (k == 3 || zc <= 1e-12 * cp_norm) {
        // cp depends on the active normals: only a multiplier can give way, else no point
        // satisfies them all.
        if (l < 0) return {false, x, {-1, -1, -1}};
        for (int j = 0; j < k; ++j) u[j] -= t2 * r[j];
        up += t2;
        drop(l);
        continue;
      }
      const double t1 = -(cp.dot(x) - constraints[p].e) / zc;
      const double t = std::min(t1, t2);
      x += t * z;
      for (int j = 0; j < k; ++j) u[j] -= t * r[j];
      up += t;
      if (t2 < t1) {
        drop(l);
        continue;
      }
      active[k] = p;
      active_c[k] = cp;
      gn[k] = gcp;
      u[k] = up;
      ++k;
      moved = true;
      break;
    }
  }
  return {false, x, {-1, -1, -1}};
}

MinimizerResult minimize_constrained(const Matrix3d& G, const Vector3d& g,
                                     const std::vector<HalfSpace>& constraints, const int* start) {
  MinimizerResult r = dual_active_set(G, g, constraints, start);
  // Whatever the path, the point returned meets the KKT conditions, so it is the optimum; only a
  // verdict of infeasibility rests on the path's rounding (a warm start on ill-conditioned planes
  // reached one the cold run did not): such a verdict is checked from a cold start.
  if (!r.feasible && start) r = dual_active_set(G, g, constraints, nullptr);
  return r;
}

bool satisfies_all(const std::vector<HalfSpace>& constraints, const Vector3d& x) {
  for (const HalfSpace& h : constraints) {
    const double s = h.c.dot(x) - h.e;
    if (s < 0 && s < -violation_tolerance(h, x)) return false;
  }
  return true;
}

MinimizerResult minimize_by_enumeration(const Matrix3d& G, const Vector3d& g,
                                        const std::vector<HalfSpace>& constraints,
                                        double feasibility_tolerance) {
  const Matrix3d Gi = G.inverse();
  const int n = int(constraints.size());
  MinimizerResult best;
  double best_value = std::numeric_limits<double>::infinity();
  auto consider = [&](const int* subset, int m) {
    Vector3d x = Gi * g;
    if (m > 0) {
      Eigen::MatrixXd N(3, m);
      Eigen::VectorXd e(m);
      for (int j = 0; j < m; ++j)
        N.col(j) = constraints[subset[j]].c, e[j] = constraints[subset[j]].e;
      const Eigen::MatrixXd M = N.transpose() * Gi * N;
      Eigen::FullPivLU<Eigen::MatrixXd> lu(M);
      if (lu.rank() < m) return;
      const Eigen::VectorXd lambda = lu.solve(e - N.transpose() * x);
      x += Gi * N * lambda;
    }
    for (int i = 0; i < n; ++i)
      if (constraints[i].c.dot(x) - constraints[i].e < -feasibility_tolerance) return;
    const double value = 0.5 * x.dot(G * x) - g.dot(x);
    if (value < best_value) best_value = value, best = {true, x, {-1, -1, -1}};
  };
  consider(nullptr, 0);
  for (int i = 0; i < n; ++i) {
    int s1[1] = {i};
    consider(s1, 1);
    for (int j = i + 1; j < n; ++j) {
      int s2[2] = {i, j};
      consider(s2, 2);
      for (int l = j + 1; l < n; ++l) {
        int s3[3] = {i, j, l};
        consider(s3, 3);
      }
    }
  }
  return best;
}

}  // namespace safehull::detail
