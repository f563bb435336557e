// Generates the small example flight of tests/data/example-flight from the SDK forward model:
// a coning, spinning payload (the 1978 star-sensor attitude of physics.md sec. 5) climbing
// through a centred-dipole field, counted by the exact RLCD model (sec. 4.1), with
// light-time added to the time codes and a few deliberately bad telemetry rows.
//
// The dipole is the degree-1 part of IGRF 1975 (g10, g11, h11); it stands in for a field model
// until one is loaded from a stage. Truth is written beside the flight (formats.md).

#include <fmt/format.h>
#include <fmt/os.h>

#include <CLI/CLI.hpp>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>

#include "larmor/geo/earth_rotation.hpp"
#include "larmor/geo/geodesy.hpp"
#include "larmor/geo/time.hpp"
#include "larmor/physics/attitude.hpp"
#include "larmor/physics/magnetometer.hpp"
#include "larmor/physics/rlcd.hpp"
#include "larmor/units.hpp"

namespace fs = std::filesystem;
using namespace larmor;

namespace {

using larmor::units::degree;

double wrap_degrees(double angle_rad) {
  const double d = std::fmod(angle_rad / degree, 360.0);
  return d < 0 ? d + 360.0 : d;
}

struct Scenario {
  std::string launch_utc = "1978-03-09T08:13:10Z";
  geo::Geodetic site{65.12 * degree, -147.48 * degree, 200.0};
  double t_begin_s = 100, t_end_s = 160;  // telemetry window (payload time)
  double apogee_time_s = 292, apogee_height_m = 310e3;
  double ground_speed_m_per_s = 469, azimuth = 28 * degree;
  physics::BiasField bias{9957, 7.78 * degree, 22.6 * degree};
  double K_Hz_per_nT = 3.49854, f_R_Hz = 1e6;
};

// Parabolic climb and a straight ground track on a sphere of the local radius: a simple,
// smooth track for the example; the 1978 simulator has its own trajectory model.
geo::Geodetic position(const Scenario& s, double t) {
  const double a = s.apogee_height_m / (s.apogee_time_s * s.apogee_time_s);
  const double height = s.site.height + a * t * (2 * s.apogee_time_s - t);
  const double range = s.ground_speed_m_per_s * t / 6.371e6;
  const double lat = s.site.latitude + range * std::cos(s.azimuth);
  const double lon = s.site.longitude + range * std::sin(s.azimuth) / std::cos(s.site.latitude);
  return {lat, lon, height};
}

// Centred dipole from the degree-1 Gauss coefficients (nT), field in ECEF at an ECEF point.
Eigen::Vector3d dipole_field_ecef_nT(const Eigen::Vector3d& r) {
  constexpr double g10 = -30186, g11 = -2036, h11 = 5735, a = 6371.2e3;
  // V = a (a/r)^2 (m . u) with m = (g11, h11, g10), so B = -grad V = (a/r)^3 (3 (m.u) u - m):
  // at the north pole B = 2 g10 z, pointing down for g10 < 0.
  const Eigen::Vector3d m(g11, h11, g10);
  const double rn = r.norm();
  const Eigen::Vector3d u = r / rn;
  return std::pow(a / rn, 3) * (3 * u.dot(m) * u - m);
}

// Writes through a temporary name so an interrupted run leaves no truncated file.
void write_file(const fs::path& file, const std::string& text) {
  const auto temporary = file.string() + ".partial";
  std::ofstream(temporary) << text;
  fs::rename(temporary, file);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "Generate the example flight folder (with simulator truth) from the SDK forward model"};
  std::string out_dir;
  unsigned seed = 1978;
  app.add_option("out", out_dir, "flight folder to write")->required();
  app.add_option("--seed", seed, "seed of the random counter phases");
  CLI11_PARSE(app, argc, argv);

  const Scenario s;
  const geo::FlightClock clock(s.launch_utc);
  const geo::EarthRotation rotation(clock, s.t_begin_s - 5, s.t_end_s + 5, 10.0);
  const auto attitude = physics::star_sensor_attitude_1978();
  const physics::ScalarMagnetometer magnetometer{s.K_Hz_per_nT, s.bias};

  auto field_inertial = [&](double t) {
    const auto p = geo::geodetic_to_ecef(position(s, t));
    return Eigen::Vector3d(rotation.ecef_to_inertial(t) * dipole_field_ecef_nT(p));
  };
  auto frequency = [&](double t) {
    return magnetometer.frequency_Hz(attitude.body_to_inertial(t).transpose() * field_inertial(t));
  };

  // A level mid-way between the lowest maximum and highest minimum of f over the window.
  double lowest_max = INFINITY, highest_min = 0;
  for (double t0 = s.t_begin_s; t0 < s.t_end_s; t0 += 0.4) {
    double lo = INFINITY, hi = 0;
    for (int k = 0; k < 200; ++k) {
      const double f = frequency(t0 + 0.4 * k / 200);
      lo = std::min(lo, f);
      hi = std::max(hi, f);
    }
    lowest_max = std::min(lowest_max, hi);
    highest_min = std::max(highest_min, lo);
  }
  std::mt19937_64 random(seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  physics::RlcdSettings settings;
  settings.level_Hz = std::round(0.5 * (lowest_max + highest_min));
  settings.reference_frequency_Hz = s.f_R_Hz;
  settings.larmor_phase_cycles = unit(random);
  settings.reference_phase_cycles = unit(random);
  settings.search_step_s = 0.4 / 64;
  settings.t_begin_s = s.t_begin_s;
  settings.t_end_s = s.t_end_s;
  const auto spins = physics::count_spins(frequency, settings);

  fs::create_directories(out_dir);
  const fs::path dir(out_dir);
  const std::string header = fmt::format(
      "# Example flight generated by larmor-make-example-flight --seed {} (SDK forward model:\n"
      "# 1978 star-sensor attitude, IGRF-1975 dipole field, exact RLCD counts). Do not edit.\n",
      seed);

  write_file(dir / "flight.yaml",
             fmt::format("{}name: example-flight\nlaunch_utc: {}\nstation:\n  lat_deg: 65.12\n"
                         "  lon_deg: -147.48\n  height_m: 200\nmagnetometer:\n  K_Hz_per_nT: {}\n"
                         "  f_R_Hz: {}\n  f_ref_Hz: {}\n  bias:\n    B0_nT: 9957\n"
                         "    gamma_deg: 7.78\n    psi0_deg: 22.6\n    sigma_B0_nT: 20\n"
                         "    sigma_gamma_deg: 0.29\n",
                         header, s.launch_utc, s.K_Hz_per_nT, s.f_R_Hz, settings.level_Hz));

  std::string trajectory = header + "t_s,lat_deg,lon_deg,height_m\n";
  for (int t = int(s.t_begin_s) - 5; t <= int(s.t_end_s) + 5; ++t) {
    const auto p = position(s, t);
    trajectory += fmt::format("{},{:.7f},{:.7f},{:.2f}\n", t, p.latitude / degree,
                              p.longitude / degree, p.height);
  }
  write_file(dir / "trajectory.csv", trajectory);

  // Telemetry rows, with a dropout of two spins and three bad rows that the reader must
  // flag or exclude: a duplicate, a corrupted count within the formats.md bounds, an
  // unreadable row.
  const std::size_t dropout = spins.size() / 2, duplicate = spins.size() / 4,
                    corrupted = 3 * spins.size() / 4, unreadable = spins.size() / 8;
  std::string counts = header + "spin,t1_rx_s,R1,R2,C1,C2\n";
  std::string truth = header +
                      "spin,t_max_s,t_mid_s,Bg_nT,theta_deg,theta_c_deg,phi_c_deg,SRA_deg,CRA_deg,"
                      "rho_deg,RA_C_deg,DE_C_deg,Bg_mid_nT,theta_mid_deg\n";
  for (std::size_t n = 0; n < spins.size(); ++n) {
    const auto& spin = spins[n];
    const double light_time =
        geo::straight_line_distance(s.site, position(s, spin.t1_s)) / units::speed_of_light_m_per_s;
    std::string row = fmt::format("{},{:.7f},{},{},{},{}\n", n, spin.t1_s + light_time, spin.R1,
                                  spin.R2, spin.C1, spin.C2);
    if (n == dropout || n == dropout + 1) continue;
    if (n == corrupted)
      row = fmt::format("{},{:.7f},{},{},{},{}\n", n, spin.t1_s + light_time, spin.R1, spin.R2,
                        spin.C1 + 4096, spin.C2);
    if (n == unreadable)
      row = fmt::format("{},{:.7f},{},{},x{},{}\n", n, spin.t1_s + light_time, spin.R1, spin.R2,
                        spin.C1, spin.C2);
    counts += row;
    if (n == duplicate) counts += row;

    auto angles_at = [&](double t) {
      const auto B = field_inertial(t);
      return std::pair{B.norm(), physics::field_angles(B, attitude.coning_to_inertial(t),
                                                       attitude.body_to_inertial(t))};
    };
    const auto [Bg, a] = angles_at(spin.t_peak_s);
    const double t_mid = 0.5 * (spin.t1_s + spin.t3_s);
    const auto [Bg_mid, a_mid] = angles_at(t_mid);
    const auto att = attitude.angles(spin.t_peak_s);
    const auto C = attitude.coning_center_ra_de(spin.t_peak_s);
    truth += fmt::format(
        "{},{:.9f},{:.9f},{:.6f},{:.9f},{:.9f},{:.9f},{:.9f},{:.9f},{:.9f},{:.9f},"
        "{:.9f},{:.6f},{:.9f}\n",
        n, spin.t_peak_s, t_mid, Bg, a.theta / degree, a.theta_c / degree, wrap_degrees(a.phi_c),
        wrap_degrees(att.spin_rotation), wrap_degrees(att.coning_rotation),
        att.coning_angle / degree, C.right_ascension / degree, C.declination / degree, Bg_mid,
        a_mid.theta / degree);
  }
  write_file(dir / "magnetometer_spins.csv", counts);
  write_file(dir / "truth_spins.csv", truth);
  write_file(dir / "truth_params.yaml",
             fmt::format("{}seed: {}\nfield_model: centred dipole, IGRF 1975 g10 g11 h11\n"
                         "attitude: physics.md sec. 5 star-sensor values\nf_ref_Hz: {}\n"
                         "bad_rows: {{dropout: [{}, {}], duplicate: {}, corrupted_C1: {}, "
                         "unreadable: {}}}\n",
                         header, seed, settings.level_Hz, dropout, dropout + 1, duplicate,
                         corrupted, unreadable));
  fmt::print("wrote {} spins to {}\n", spins.size(), out_dir);
  return 0;
}
