// How a course's curvature enters the closed loop (docs/science/model.md, "Courses"): the
// steady state of a linear compensatory driver on a constant-radius arc against the closed
// loop's final-value theorem (closed forms derived by hand, not from the program's matrices),
// mirror symmetry, the straight lead-in of the warm-up, and a straight course taking today's
// path bit for bit in both kernels.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <complex>
#include <memory>
#include <numbers>
#include <stdexcept>
#include <string>
#include <vector>

#include "drivepop/engine/course.hpp"
#include "drivepop/engine/measure_catalogue.hpp"
#include "drivepop/engine/stepper.hpp"

using namespace drivepop::engine;

namespace {

constexpr double kFt = 0.3048;  // m per ft
constexpr double kDegPerRad = 180.0 / std::numbers::pi;

// The linear compensatory driver: no gates, no make-work, no drift; no gust.
Environment quiet(std::shared_ptr<const Course> course) {
  Environment e;
  e.gust.kind = GustKind::kNone;
  e.course = std::move(course);
  return e;
}

// The last sample of a noise-free run (its y, psi and steering), and how far y moved over the
// last 10 s (the transient left).
struct Final {
  double y, psi, delta, drift;
};

Final settle(const Vehicle& v, const Driver& d, const Environment& env,
             const SimulationOptions& so) {
  const ClosedLoop loop(v, d, env, so);
  HistoryBuffer h;
  RunOptions ro;
  ro.noise = false;
  ro.history = &h;
  const RunMeasures m = simulate_run(loop, {1, 0, 0, 0}, ro);
  EXPECT_FALSE(m.diverged);
  const std::size_t last = h.y.size() - 1,
                    back = last - static_cast<std::size_t>(std::llround(10.0 / so.dt_s));
  return {h.y[last], h.psi[last], h.delta[last], std::abs(h.y[last] - h.y[back])};
}

// An arc of radius_ft (signed: > 0 left) that lasts the whole window and more.
std::shared_ptr<const Course> arc(double radius_ft, double speed, const SimulationOptions& so) {
  return std::make_shared<const Course>(
      constant_radius_course(0.0, radius_ft, speed * (so.duration_s + 10.0), 0.0));
}

SimulationOptions long_window(double duration_s = 295.0) {
  SimulationOptions so;
  so.warmup_s = 5.0;
  so.duration_s = duration_s;
  so.divergence_bound_ft = 1000.0;
  return so;
}

// Two Table 4 style drivers (gates off), tau 0.5 and 0.35.
std::vector<Driver> linear_drivers() {
  return {{0.54, 1.13, 0.0, 0.0, 0.5, 0.0, 0.0}, {0.9, 1.4, 0.0, 0.0, 0.35, 0.0, 0.0}};
}

// The steady state of a model that rests with psi = 0 (eq. 27, the double integrator): the
// transient gone, D = d_ss, y = -d_ss / k_y, psi = 0, each to 1e-9 relative.
void expect_settled_without_heading(const Final& f, double d_ss, double k_y) {
  ASSERT_LT(f.drift, 1e-12);
  EXPECT_NEAR(f.delta, d_ss, 1e-9 * std::abs(d_ss));
  EXPECT_NEAR(f.y, -d_ss / k_y, 1e-9 * std::abs(d_ss / k_y));
  EXPECT_LT(std::abs(f.psi), 1e-9 * std::abs(d_ss));
}

// Mirror symmetry (below): an arc, a clothoid curve and the double lane change; every model.
std::vector<Course> mirror_courses() {
  return {constant_radius_course(100.0, 1500.0, 2000.0, 500.0),
          clothoid_curve_course(50.0, 300.0, 800.0, 400.0, 300.0, 50.0), iso3888_1_course()};
}

std::vector<Vehicle> mirror_vehicles() {
  return {thesis_vehicle(), Vehicle::bicycle(BicycleParams{}),
          Vehicle::double_integrator({0.5, 1.17})};
}

Course mirrored(const Course& c) {
  std::vector<CourseSegment> s(c.segments().begin(), c.segments().end());
  for (CourseSegment& g : s) {
    g.curvature_start_per_ft = -g.curvature_start_per_ft;
    g.curvature_end_per_ft = -g.curvature_end_per_ft;
  }
  return Course(s);
}

// A gated driver, noise off, on course c and on its mirror: the per-step curvature (and the
// feed-forward, when `a` has a gain) of the mirror is the negated array, and y, psi and the
// steering are negated at every sample. Returns how many samples had y != 0.
std::size_t expect_negated_runs(const Vehicle& v, const Course& c, const Anticipation& a) {
  SimulationOptions so;
  so.warmup_s = 5.0;
  so.duration_s = 40.0;
  const Driver gated{0.54, 1.13, 0.59, 0.28, 0.5, 0.0552, 0.1847};
  Environment el = quiet(std::make_shared<const Course>(c));
  Environment er = quiet(std::make_shared<const Course>(mirrored(c)));
  el.anticipation = er.anticipation = a;
  const ClosedLoop l(v, gated, el, so), r(v, gated, er, so);
  const std::vector<double> kl = path_curvature(l), kr = path_curvature(r);
  EXPECT_EQ(kl.size(), kr.size());
  for (std::size_t k = 0; k < std::min(kl.size(), kr.size()); ++k) EXPECT_EQ(kl[k], -kr[k]) << k;
  const std::vector<double> fl = anticipation_per_step(l), fr = anticipation_per_step(r);
  EXPECT_EQ(fl.empty(), a.gain == 0.0);
  EXPECT_EQ(fl.size(), fr.size());
  for (std::size_t k = 0; k < std::min(fl.size(), fr.size()); ++k) EXPECT_EQ(fl[k], -fr[k]) << k;
  HistoryBuffer hl, hr;
  RunOptions ro;
  ro.noise = false;
  ro.history = &hl;
  simulate_run(l, {1, 0, 0, 0}, ro);
  ro.history = &hr;
  simulate_run(r, {1, 0, 0, 0}, ro);
  EXPECT_EQ(hl.y.size(), hr.y.size());
  std::size_t nonzero = 0, first_bad = hl.y.size();
  for (std::size_t k = 0; k < std::min(hl.y.size(), hr.y.size()); ++k) {
    if (first_bad == hl.y.size() &&
        (hl.y[k] != -hr.y[k] || hl.psi[k] != -hr.psi[k] || hl.delta[k] != -hr.delta[k]))
      first_bad = k;
    nonzero += hl.y[k] != 0.0;
  }
  EXPECT_EQ(first_bad, hl.y.size()) << "first sample not negated";
  return nonzero;
}

}  // namespace

// Final-value theorem on an arc of curvature kappa (step input at the window's start). With the
// loop stable and the driver linear, D = delta_L and tau delta_L' + delta_L = -k_y y - k_psi psi,
// so at DC D_ss = -k_y y_ss - k_psi psi_ss. Eq. 27: the path acceleration -u^2 kappa enters y''
// with transfer 1/s^2 and psi = k1 y', so at rest psi_ss = 0 and the steering's lateral
// acceleration cancels the path's: a_y = u^2 kappa, a_y/D = K (s + a)/(s^2 + b s + c) -> K a/c at
// s = 0, D_ss = c u^2 kappa / (K a), K = 3.92 u gain_scale. The zero-order hold keeps the DC gain
// and a held correction is constant at rest, so the sampled loop rests on the same values: the
// tolerance 1e-9 relative is rounding over 30000 steps (the transient left after 295 s is checked
// to be below 1e-12 ft first). A wrong sign, u instead of u^2 or a missing factor is off by 100 %
// or more.
TEST(CourseKinematics, CarsonSteadyStateOnAnArcIsTheFinalValue) {
  const SimulationOptions so = long_window();
  for (const double gain_scale : {7.26e-4, 1.2e-3})
    for (const double radius : {5000.0, -2000.0, 1000.0}) {
      CarsonParams p;
      p.gain_scale = gain_scale;
      const Vehicle v = Vehicle::carson(p);
      const double u = p.speed_ft_per_s, kappa = 1.0 / radius;
      const double d_ss = p.c * u * u * kappa / (3.92 * u * p.gain_scale * p.a);
      for (const Driver& d : linear_drivers()) {
        SCOPED_TRACE("R " + std::to_string(radius) + " gain_scale " + std::to_string(gain_scale) +
                     " k_y " + std::to_string(d.k_y));
        const Final f = settle(v, d, quiet(arc(radius, u, so)), so);
        expect_settled_without_heading(f, d_ss, d.k_y);
      }
    }
}

// Double integrator: y'' = k D - u^2 kappa, psi = k1 y': D_ss = u^2 kappa / k, psi_ss = 0.
TEST(CourseKinematics, DoubleIntegratorSteadyStateOnAnArcIsTheFinalValue) {
  const SimulationOptions so = long_window();
  for (const double speed : {80.67, 50.0})
    for (const double radius : {3000.0, -1500.0}) {
      const DoubleIntegratorParams p{0.5, 1.17, speed};
      const Vehicle v = Vehicle::double_integrator(p);
      const double d_ss = speed * speed / radius / p.k_ft_per_s2_per_deg;
      for (const Driver& d : linear_drivers()) {
        SCOPED_TRACE("R " + std::to_string(radius) + " u " + std::to_string(speed));
        const Final f = settle(v, d, quiet(arc(radius, speed, so)), so);
        expect_settled_without_heading(f, d_ss, d.k_y);
      }
    }
}

// Single track in the path's frame (psi' = r - u kappa, y' = v + u psi): at rest r = u kappa, and
// the textbook steady turn gives the road-wheel angle delta_f = L kappa + (m u^2 kappa / L)
// (b/C_f - a/C_r) (understeer) and the side slip beta = v/u = b kappa - m u^2 kappa a / (L C_r)
// (the rear axle's force m u^2 kappa a / L); y' = 0 then leaves psi_ss = -beta, not zero, so the
// driver's k_psi term counts: y_ss = -(D_ss + k_psi psi_ss) / k_y with D_ss = delta_f
// steering_ratio in deg. SI inside (kappa / 0.3048 per m, u 0.3048 u_ft). Tolerance as above
// (the window 595 s: k_y 0.54 leaves 5e-11 ft of transient at 295 s).
TEST(CourseKinematics, BicycleSteadyStateOnAnArcIsTheSteadyTurn) {
  const SimulationOptions so = long_window(595.0);  // a slower mode than eq. 27's loop
  for (const double radius : {1000.0, -3000.0}) {
    const BicycleParams p;
    const Vehicle v = Vehicle::bicycle(p);
    const double u = p.speed_ft_per_s * kFt, k = 1.0 / (radius * kFt);
    const double a = p.front_axle_m, b = p.rear_axle_m, L = a + b, m = p.mass_kg;
    const double Cf = p.cornering_front_n_per_rad, Cr = p.cornering_rear_n_per_rad;
    const double delta_f = L * k + m * u * u * k / L * (b / Cf - a / Cr);
    const double beta = b * k - m * u * u * k * a / (L * Cr);
    const double d_ss = delta_f * p.steering_ratio * kDegPerRad;
    const double psi_ss = -beta * kDegPerRad;
    for (const Driver& d : linear_drivers()) {
      SCOPED_TRACE("R " + std::to_string(radius) + " k_y " + std::to_string(d.k_y));
      const Final f = settle(v, d, quiet(arc(radius, p.speed_ft_per_s, so)), so);
      ASSERT_LT(f.drift, 1e-12);
      const double y_ss = -(d_ss + d.k_psi * psi_ss) / d.k_y;
      EXPECT_NEAR(f.delta, d_ss, 1e-9 * std::abs(d_ss));
      EXPECT_NEAR(f.psi, psi_ss, 1e-9 * std::abs(psi_ss));
      EXPECT_NEAR(f.y, y_ss, 1e-9 * std::abs(y_ss));
    }
  }
}

// Mirror: negating every curvature negates y, psi and the steering at every sample, exactly. Noise
// off (the loop is then linear but for the gates, which are odd: |e| >= y0), IEEE arithmetic
// rounds a negated operand to the negated result, and the per-step curvature of the mirrored
// course is the negated array (checked first): so the two runs are negations of each other
// value for value (== on doubles: -0 and +0 compare equal; the lead-in's zeros carry no sign).
// Gated drivers, every vehicle model, an arc, a clothoid curve and the double lane change.
TEST(CourseKinematics, MirroredCourseGivesExactlyNegatedRuns) {
  std::size_t nonzero = 0;
  for (const Course& c : mirror_courses())
    for (const Vehicle& v : mirror_vehicles()) {
      SCOPED_TRACE(v.name() + " on " + std::string(c.segments()[1].name));
      nonzero += expect_negated_runs(v, c, Anticipation{});
    }
  EXPECT_GT(nonzero, 1000u);  // the runs did leave the centre line
}

// The same with the anticipatory feed-forward on (gain 0.8, preview 1 s): its per-step array is
// the vehicle's G_kappa times the previewed mean curvature, so the mirrored course's array is
// the negated one (checked), and the runs are again negations value for value.
TEST(Anticipation, MirroredCourseGivesExactlyNegatedRuns) {
  std::size_t nonzero = 0;
  for (const Course& c : mirror_courses())
    for (const Vehicle& v : mirror_vehicles()) {
      SCOPED_TRACE(v.name() + " on " + std::string(c.segments()[1].name));
      nonzero += expect_negated_runs(v, c, Anticipation{0.8, 1.0});
    }
  EXPECT_GT(nonzero, 1000u);
}

// The warm-up is a straight lead-in: with noise on, a run on a course equals the straight run
// value for value until the window starts (t = warmup_s), and differs after it.
TEST(CourseKinematics, WarmupIsDrivenOnAStraightLeadIn) {
  SimulationOptions so;
  so.warmup_s = 10.0;
  so.duration_s = 20.0;
  const Driver d{0.54, 1.13, 0.59, 0.28, 0.5, 0.0552, 0.1847};
  Environment curved;
  curved.course = std::make_shared<const Course>(constant_radius_course(0.0, -2000.0, 5000.0, 0));
  const ClosedLoop a(thesis_vehicle(), d, Environment{}, so), b(thesis_vehicle(), d, curved, so);
  HistoryBuffer ha, hb;
  RunOptions ro;
  ro.history = &ha;
  simulate_run(a, {5, 1, 2, 0}, ro);
  ro.history = &hb;
  simulate_run(b, {5, 1, 2, 0}, ro);
  const std::size_t window = static_cast<std::size_t>(std::llround(so.warmup_s / so.dt_s));
  for (std::size_t k = 0; k <= window; ++k) ASSERT_EQ(ha.y[k], hb.y[k]) << k;
  EXPECT_NE(ha.y[window + 2], hb.y[window + 2]);
  EXPECT_GT(hb.y.back() - ha.y.back(), 1.0);  // a right curve: the driver sits to its outside
}

// A course without curvature (the built-in straight course, or lines with cone lanes) takes
// today's path: the same bits as no course, in the scalar and the batched kernel (double and
// float state), noise on.
TEST(CourseKinematics, StraightCourseIsBitIdenticalToNoCourse) {
  SimulationOptions so;
  so.warmup_s = 5.0;
  so.duration_s = 30.0;
  const std::vector<Driver> ds = {{0.54, 1.13, 0.59, 0.28, 0.5, 0.0552, 0.1847},
                                  {0.61, 1.06, 0.67, 0.36, 0.35, 0.0693, 0.2990}};
  const std::vector<RunKey> keys = {{3, 0, 0, 0}, {3, 0, 1, 0}};
  Environment none, straight, lines;
  straight.course = std::make_shared<const Course>(straight_course());
  lines.course = std::make_shared<const Course>(
      Course({{"a", 300.0, 0.0, 0.0}, {"b", 400.0, 0.0, 0.0}}, {{"gate", 10.0, 50.0, -4.0, 4.0}}));
  for (const Vehicle& v : {thesis_vehicle(), Vehicle::bicycle(BicycleParams{}),
                           Vehicle::double_integrator({0.5, 1.17})})
    for (const Precision prec : {Precision::kDouble, Precision::kFloat}) {
      so.precision = prec;
      const std::vector<const Kernel*> kernels =
          prec == Precision::kDouble ? std::vector<const Kernel*>{&default_kernel(), nullptr}
                                     : std::vector<const Kernel*>{&default_kernel()};
      for (const Kernel* kern : kernels) {
        const ScalarKernel scalar;
        const Kernel& k = kern ? *kern : scalar;
        SCOPED_TRACE(v.name() + " " + k.name() + " " + to_string(prec));
        std::vector<RunMeasures> ref(2), got(2);
        k.run({v, none, so, ds, keys}, ref);
        for (const Environment* e : {&straight, &lines}) {
          k.run({v, *e, so, ds, keys}, got);
          for (std::size_t i = 0; i < ref.size(); ++i) EXPECT_TRUE(bitwise_equal(ref[i], got[i]));
        }
      }
    }
}

// Eq. 27 with a = 0 has no state that takes the path acceleration with transfer 1/s^2 (its y
// integrates once less): a curved course is refused, naming it; a straight one still runs.
TEST(CourseKinematics, VehicleWithoutPathInputRefusesACurvedCourse) {
  CarsonParams p;
  p.a = 0.0;
  const Vehicle v = Vehicle::carson(p);
  EXPECT_EQ(v.B_path().size(), 0);
  Environment curved, straight;
  curved.course = std::make_shared<const Course>(constant_radius_course(0, 1000.0, 1000.0, 0));
  straight.course = std::make_shared<const Course>(straight_course());
  const Driver d{0.5, 1.0, 0, 0, 0.5, 0, 0};
  try {
    const ClosedLoop loop(v, d, curved, SimulationOptions{});
    ADD_FAILURE() << "accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("course"), std::string::npos) << e.what();
  }
  EXPECT_NO_THROW(ClosedLoop(v, d, straight, SimulationOptions{}));
}

// Anticipation (Environment::anticipation): G_kappa from the vehicle's matrices against the
// closed forms above (eq. 27 c u^2 / (K a), double integrator u^2 / k, bicycle delta_f per kappa
// times the steering ratio; relative 1e-12: one LU solve of a 5 x 5 system).
TEST(Anticipation, SteadySteeringPerCurvatureIsTheClosedForm) {
  const CarsonParams c;
  const double uc = c.speed_ft_per_s;
  EXPECT_NEAR(steady_steering_per_curvature(Vehicle::carson(c)),
              c.c * uc * uc / (3.92 * uc * c.gain_scale * c.a), 1e-12 * 1e6);
  const DoubleIntegratorParams di{0.5, 1.17, 50.0};
  EXPECT_NEAR(steady_steering_per_curvature(Vehicle::double_integrator(di)), 50.0 * 50.0 / 0.5,
              1e-12 * 5000.0);
  const BicycleParams p;
  const double u = p.speed_ft_per_s * kFt, a = p.front_axle_m, b = p.rear_axle_m, L = a + b;
  const double per_m = L + p.mass_kg * u * u / L *
                               (b / p.cornering_front_n_per_rad - a / p.cornering_rear_n_per_rad);
  const double g = per_m / kFt * p.steering_ratio * kDegPerRad;  // deg per 1/ft (kappa/kFt per m)
  EXPECT_NEAR(steady_steering_per_curvature(Vehicle::bicycle(p)), g, 1e-12 * std::abs(g));
}

// On an arc (gates off, no noise) the feed-forward g G_kappa kappa adds to D_ss's supply: at rest
// D_ss is unchanged (the vehicle needs it), the driver's share is (1 - g) D_ss, so
// y_ss = -((1 - g) D_ss + k_psi psi_ss) / k_y (final-value theorem as above). eq. 27 and the
// double integrator rest with psi_ss = 0: g = 1 cancels the offset, g = 0.5 halves it. The
// bicycle keeps psi_ss = -beta: g = 1 leaves -k_psi psi_ss / k_y (its G_kappa is the vehicle's
// steering, not the driver's heading term). Tolerance as above; y_ss = 0 within 1e-9 of the g = 0
// offset.
TEST(Anticipation, GainCancelsOrScalesTheSteadyOffset) {
  const CarsonParams cp;
  const BicycleParams bp;
  const DoubleIntegratorParams dp{0.5, 1.17, 80.67};
  const double radius = 2000.0;
  for (const Vehicle& v :
       {Vehicle::carson(cp), Vehicle::double_integrator(dp), Vehicle::bicycle(bp)}) {
    const bool bike = v.name() == "bicycle";
    const SimulationOptions so = long_window(bike ? 595.0 : 295.0);
    const double d_ss = steady_steering_per_curvature(v) / radius;
    double psi_ss = 0.0;
    if (bike) {
      const double u = bp.speed_ft_per_s * kFt, k = 1.0 / (radius * kFt);
      const double a = bp.front_axle_m, b = bp.rear_axle_m, L = a + b;
      psi_ss =
          -(b * k - bp.mass_kg * u * u * k * a / (L * bp.cornering_rear_n_per_rad)) * kDegPerRad;
    }
    for (const double g : {1.0, 0.5, 0.0}) {
      Environment env = quiet(arc(radius, v.speed_ft_per_s(), so));
      env.anticipation = {g, 1.0};
      const Driver d = linear_drivers()[0];
      SCOPED_TRACE(v.name() + " g " + std::to_string(g));
      const Final f = settle(v, d, env, so);
      ASSERT_LT(f.drift, 1e-12);
      const double y_ss = -((1.0 - g) * d_ss + d.k_psi * psi_ss) / d.k_y;
      EXPECT_NEAR(f.y, y_ss, 1e-9 * std::abs(d_ss / d.k_y));
      EXPECT_NEAR(f.delta, d_ss, 1e-9 * std::abs(d_ss));
    }
  }
}

TEST(Anticipation, InvalidPreviewIsRefused) {
  Environment e;
  e.anticipation.preview_s = -1.0;
  EXPECT_THROW(validate(e), ParameterError);
  e.anticipation.preview_s = 1.0;
  e.anticipation.gain = std::nan("");
  EXPECT_THROW(validate(e), ParameterError);
}

// Preview T_p moves the feed-forward earlier by T_p / dt steps, exactly (the same curvature
// means, read ahead), on a clothoid entry; past the end of the run the shifted array holds what
// lies beyond.
TEST(Anticipation, PreviewShiftsTheFeedForwardByThePreviewTime) {
  SimulationOptions so;
  so.warmup_s = 5.0;
  so.duration_s = 40.0;
  const auto course = std::make_shared<const Course>(
      clothoid_curve_course(100.0, 400.0, 1500.0, 600.0, 400.0, 200.0));
  Environment e0 = quiet(course), e1 = quiet(course);
  e0.anticipation = {0.8, 0.0};
  e1.anticipation = {0.8, 1.25};
  const Vehicle v = thesis_vehicle();
  const Driver d = linear_drivers()[0];
  const std::vector<double> f0 = anticipation_per_step(ClosedLoop(v, d, e0, so));
  const std::vector<double> f1 = anticipation_per_step(ClosedLoop(v, d, e1, so));
  ASSERT_EQ(f0.size(), f1.size());
  const std::size_t p = 125;
  double largest = 0.0;
  for (std::size_t k = 0; k + p < f0.size(); ++k) {
    ASSERT_EQ(f1[k], f0[k + p]) << k;
    largest = std::max(largest, std::abs(f0[k + p]));
  }
  EXPECT_GT(largest, 0.0);
  // The first course step holds the previewed curvature in f1 1.25 s earlier (the entry begins 100
  // ft, 124 steps, in).
  const std::size_t k_course = 500;
  EXPECT_EQ(f0[k_course - 1], 0.0);
  EXPECT_NE(f1[k_course + 200 - p], 0.0);
}

// The feed-forward's whole response, not only its input array: with the driver linear (gates
// off), noise and gust off, the loop is linear and time-invariant, so the response to the
// feed-forward alone, Delta_T = x(g, T_p) - x(g = 0) for x in y, psi and the steering, is
// (1) zero, exactly, until the previewed curvature first is nonzero (T_p before the course's
// entry) and nonzero from then on; (2) the preview-0 response moved T_p / dt steps earlier,
// Delta_T[k] = Delta_0[k + p] (superposition and time invariance; the difference of two runs
// carries rounding, so 1e-9 of its largest value); (3) linear in the gain, Delta(g/2) =
// Delta(g)/2 to the same tolerance. On eq. 27, the bicycle and the double integrator, a clothoid
// curve entered 400 ft (and about 5 s at their speeds) into the window.
TEST(Anticipation, FeedForwardResponseLeadsByThePreviewTime) {
  SimulationOptions so;
  so.warmup_s = 5.0;
  so.duration_s = 40.0;
  const auto course = std::make_shared<const Course>(
      clothoid_curve_course(400.0, 400.0, 1500.0, 600.0, 400.0, 200.0));
  const Driver d = linear_drivers()[1];
  const std::size_t p = 125;  // 1.25 s at dt 0.01
  for (const Vehicle& v : mirror_vehicles()) {
    SCOPED_TRACE(v.name());
    const auto run = [&](double g, double preview_s) {
      Environment e = quiet(course);
      e.anticipation = {g, preview_s};
      HistoryBuffer h;
      RunOptions ro;
      ro.noise = false;
      ro.history = &h;
      simulate_run(ClosedLoop(v, d, e, so), {1, 0, 0, 0}, ro);
      return h;
    };
    const HistoryBuffer base = run(0.0, 1.0), lead = run(0.8, 1.25), now = run(0.8, 0.0),
                        half = run(0.4, 1.25);
    const auto delta = [&](const HistoryBuffer& h, std::size_t k) {
      return std::array<double, 3>{h.y[k] - base.y[k], h.psi[k] - base.psi[k],
                                   h.delta[k] - base.delta[k]};
    };
    // The window starts at step warmup / dt; the entry 400 ft later, at the vehicle's speed.
    const auto window = static_cast<std::size_t>(std::llround(so.warmup_s / so.dt_s));
    const auto entry =
        window + static_cast<std::size_t>(std::floor(400.0 / v.speed_ft_per_s() / so.dt_s));
    for (std::size_t k = 0; k + p < entry; ++k)
      ASSERT_EQ(delta(lead, k), (std::array<double, 3>{0.0, 0.0, 0.0})) << k;
    EXPECT_NE(delta(lead, entry - p + 5)[2], 0.0);  // the steering answers T_p ahead
    std::array<double, 3> largest{0.0, 0.0, 0.0};
    for (std::size_t k = 0; k < base.y.size(); ++k)
      for (std::size_t j = 0; j < 3; ++j)
        largest[j] = std::max(largest[j], std::abs(delta(lead, k)[j]));
    ASSERT_GT(largest[0], 0.1);  // ft: the feed-forward moves the car
    for (std::size_t k = 0; k + p < base.y.size(); ++k) {
      const auto a = delta(lead, k), b = delta(now, k + p), c = delta(half, k);
      for (std::size_t j = 0; j < 3; ++j) {
        ASSERT_NEAR(a[j], b[j], 1e-9 * largest[j]) << k << " " << j;
        ASSERT_NEAR(c[j], 0.5 * a[j], 1e-9 * largest[j]) << k << " " << j;
      }
    }
  }
}
