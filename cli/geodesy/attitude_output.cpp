// SPDX-License-Identifier: Apache-2.0
// The three outputs of plumbctl geodesy attitude: a JSON document (--json), one CSV line
// (--csv) and a table for people (docs/plumbctl.md). Signs: docs/conventions.md §3.
#include <fmt/format.h>

#include <string>

#include "geodesy/geodesy.hpp"
#include "plumb/units.hpp"

namespace plumbctl::geodesy {
namespace {

json vec_json(const pm::Vec3& v) { return {{"n_m", v[0]}, {"e_m", v[1]}, {"u_m", v[2]}}; }

const char* method_name(const AttitudeSolution& s) {
  return s.least_squares ? "least_squares" : "three_prism";
}

void add_fit_json(const pm::RigidFit& fit, json& out) {
  out["sigma_method"] = "least_squares_a_priori";
  out["translation_m"] = vec_json(fit.translation_m);
  out["sigma0"] = fit.sigma0;
  out["redundancy"] = fit.redundancy;
  out["iterations"] = fit.iterations;
  json res = json::array();
  for (const auto& r : fit.residuals) {
    res.push_back({{"prism", r.prism},
                   {"n_m", r.residual_m[0]},
                   {"e_m", r.residual_m[1]},
                   {"u_m", r.residual_m[2]},
                   {"norm_m", r.norm_m},
                   {"normalised", r.normalised}});
  }
  out["residuals"] = res;
  json chk = json::array();
  for (const auto& c : fit.layout_check) {
    chk.push_back({{"from", c.from},
                   {"to", c.to},
                   {"measured_m", c.measured_m},
                   {"layout_m", c.layout_m},
                   {"diff_m", c.diff_m},
                   {"sigma_m", c.sigma_m},
                   {"ok", c.ok}});
  }
  out["layout_check"] = chk;
  out["layout_ok"] = fit.layout_ok;
}

void add_three_prism_json(const pm::ThreePrismSolution& three, json& out) {
  out["sigma_method"] = "first_order";
  out["s12_m"] = three.s12_m;
  out["s13_m"] = three.s13_m;
  out["theta_deg"] = three.theta_deg;
  out["x_p1_m"] = vec_json(three.x_p1_m);
  out["eq9_control"] =
      "identity (S13, theta come from the same observations; docs/geodesy.md erratum 10): use "
      "--layout for a real check";
}

void print_fit_table(const pm::RigidFit& fit) {
  fmt::print("\n  sigma0 {:.3f} (redundancy {}, {} iterations)\n", fit.sigma0, fit.redundancy,
             fit.iterations);
  fmt::print("\n  {:<8} {:>10} {:>10} {:>10} {:>8}\n", "prism", "dN [mm]", "dE [mm]", "dU [mm]",
             "|e|/sig");
  for (const auto& r : fit.residuals) {
    fmt::print("  {:<8} {:>10.2f} {:>10.2f} {:>10.2f} {:>8.2f}\n", r.prism,
               plumb::units::m_to_mm(r.residual_m[0]), plumb::units::m_to_mm(r.residual_m[1]),
               plumb::units::m_to_mm(r.residual_m[2]), r.normalised);
  }
  fmt::print("\n  {:<10} {:>12} {:>12} {:>10} {:>10}  {}\n", "distance", "measured [m]",
             "layout [m]", "diff [mm]", "sig [mm]", "check");
  for (const auto& c : fit.layout_check) {
    fmt::print("  {:<10} {:>12.4f} {:>12.4f} {:>10.2f} {:>10.2f}  {}\n", c.from + "-" + c.to,
               c.measured_m, c.layout_m, plumb::units::m_to_mm(c.diff_m),
               plumb::units::m_to_mm(c.sigma_m), c.ok ? "ok" : "FAIL");
  }
  fmt::print("  layout check: {}\n", fit.layout_ok ? "passed" : "FAILED (wrong layout or prism)");
}

}  // namespace

void print_attitude_json(const AttitudeArgs& a, const AttitudeSolution& s) {
  const auto& omega = s.omega_deg;
  json out;
  out["method"] = method_name(s);
  out["oriented"] = omega.has_value();
  out["alpha_reference"] = omega ? "north" : "circle_zero";
  out["omega_deg"] = omega ? json(*omega) : json(nullptr);
  out["precision"] = precision_json(a.precision);
  out["convention"] =
      "docs/conventions.md s3: beta > 0 when P2 (+N_PT) is lower, gamma > 0 when +E_PT is higher; "
      "aerospace pitch = -beta, roll = -gamma";
  json prisms = json::array();
  for (const auto& r : s.reduced) {
    prisms.push_back({{"prism", r.prism},
                      {"hz_deg", r.hz_deg},
                      {"v_deg", r.v_deg},
                      {"s_m", r.s_m},
                      {"n_face1", r.n_face1},
                      {"n_face2", r.n_face2}});
  }
  out["prisms"] = prisms;
  if (s.fit) add_fit_json(*s.fit, out);
  if (s.three) add_three_prism_json(*s.three, out);
  out["alpha_deg"] = s.attitude.alpha_deg;
  out["beta_deg"] = s.attitude.beta_deg;
  out["gamma_deg"] = s.attitude.gamma_deg;
  out["sigma"] = {{"alpha_deg", s.sigma.alpha_deg},
                  {"beta_deg", s.sigma.beta_deg},
                  {"gamma_deg", s.sigma.gamma_deg}};
  json cov = json::array();
  for (const auto& row : s.sigma.covariance_deg2) cov.push_back({row[0], row[1], row[2]});
  out["covariance_deg2"] = cov;
  if (const auto& m = s.monte_carlo) {
    out["monte_carlo"] = {{"trials", m->trials},
                          {"failures", m->failures},
                          {"seed", a.seed},
                          {"alpha_deg", m->sigma.alpha_deg},
                          {"beta_deg", m->sigma.beta_deg},
                          {"gamma_deg", m->sigma.gamma_deg}};
  }
  fmt::print("{}\n", out.dump(2));
}

void print_attitude_csv(const AttitudeSolution& s) {
  const auto& att = s.attitude;
  const auto& sig = s.sigma;
  const auto& fit = s.fit;
  fmt::print(
      "method,oriented,alpha_deg,beta_deg,gamma_deg,sigma_alpha_deg,sigma_beta_deg,"
      "sigma_gamma_deg,sigma0,layout_ok\n");
  fmt::print("{},{},{:.9f},{:.9f},{:.9f},{:.6f},{:.6f},{:.6f},{},{}\n", method_name(s),
             s.omega_deg ? "true" : "false", att.alpha_deg, att.beta_deg, att.gamma_deg,
             sig.alpha_deg, sig.beta_deg, sig.gamma_deg,
             fit ? fmt::format("{:.4f}", fit->sigma0) : std::string(),
             fit ? (fit->layout_ok ? "true" : "false") : "");
}

void print_attitude_table(const AttitudeArgs& a, const AttitudeSolution& s) {
  const auto& att = s.attitude;
  const auto& sig = s.sigma;
  const auto& omega = s.omega_deg;
  fmt::print("{}: {} ({} prisms, {} observations)\n", a.file,
             s.least_squares ? "least-squares rigid-body fit to the layout"
                             : "three-prism method (docs/geodesy.md eqs. 3-9)",
             s.reduced.size(), s.n_observations);
  fmt::print("precision: {}\" angles, {} mm + {} ppm distances (1-sigma)\n\n",
             a.precision.angle_arcsec, a.precision.dist_mm, a.precision.dist_ppm);
  fmt::print("  {:<14} {:>14} {:>10}  {}\n", "angle", "value [deg]", "1-sigma", "meaning");
  fmt::print("  {:<14} {:>14.6f} {:>10.4f}  {}\n", "alpha (yaw)", att.alpha_deg, sig.alpha_deg,
             omega ? fmt::format("azimuth of P1->P2 (omega = {} deg)", *omega)
                   : std::string("from the circle zero: UNORIENTED (give --omega)"));
  fmt::print("  {:<14} {:>14.6f} {:>10.4f}  {}\n", "beta (pitch)", att.beta_deg, sig.beta_deg,
             "+ when P2 (+N_PT end) is lower");
  fmt::print("  {:<14} {:>14.6f} {:>10.4f}  {}\n", "gamma (roll)", att.gamma_deg, sig.gamma_deg,
             "+ when the +E_PT end is higher");
  fmt::print("  (aerospace pitch = -beta, roll = -gamma; docs/conventions.md §3)\n");
  if (const auto& three = s.three) {
    fmt::print("\n  S12 {:.4f} m, S13 {:.4f} m, theta {:.4f} deg\n", three->s12_m, three->s13_m,
               three->theta_deg);
    fmt::print(
        "  note: the paper's eq. 9 control is an identity and checks nothing; --layout checks "
        "the prism distances\n");
  }
  if (const auto& mc = s.monte_carlo) {
    fmt::print("  Monte Carlo ({} trials, seed {}): sigma {:.4f} / {:.4f} / {:.4f} deg\n",
               mc->trials, a.seed, mc->sigma.alpha_deg, mc->sigma.beta_deg, mc->sigma.gamma_deg);
  }
  if (s.fit) print_fit_table(*s.fit);
}

}  // namespace plumbctl::geodesy
