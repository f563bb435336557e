// Fuzz target: flight.yaml, read by telemetry's read_flight_yaml and written back as the run
// folder's product. Its promises are checked on every flight it returns: finite numbers, the
// station's latitude within -90..90, a positive magnetometer calibration, a unit camera
// quaternion and an ordered field-of-view range.

#include <cmath>
#include <sstream>

#include "fuzz_support.hpp"
#include "readers.hpp"

using namespace larmor;

namespace {

void require_finite(std::initializer_list<double> values, std::string_view block) {
  for (const double value : values)
    fuzz::require(std::isfinite(value), fmt::format("a NaN or inf in {}", block));
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto file = fuzz::write_input(data, size, "flight.yaml");
  std::shared_ptr<FlightMeta> flight;
  LARMOR_FUZZ_EXPECTING_DOCUMENTED_ERRORS(file, flight = telemetry::read_flight_yaml(file));
  if (!flight) return 0;
  const auto& station = flight->station;
  require_finite({station.lat_deg, station.lon_deg, station.height_m}, "station");
  fuzz::require(std::abs(station.lat_deg) <= 90, "station.lat_deg outside -90..90");
  if (const auto& m = flight->magnetometer) {
    require_finite({m->K_Hz_per_nT, m->f_R_Hz, m->bias.B0_nT, m->bias.gamma_deg, m->bias.psi0_deg,
                    m->bias.sigma_B0_nT, m->bias.sigma_gamma_deg, m->bias.sigma_psi0_deg},
                   "magnetometer");
    fuzz::require(m->K_Hz_per_nT > 0 && m->f_R_Hz > 0, "a magnetometer calibration <= 0");
  }
  if (const auto& s = flight->star_sensor)
    require_finite({s->eta_deg, s->fov_deg, s->slit_width_deg, s->sample_rate_Hz, s->t0_s,
                    s->limiting_magnitude},
                   "star_sensor");
  if (const auto& c = flight->star_camera) {
    double norm = 0;
    for (const double q : c->q_body_from_camera) norm += q * q;
    fuzz::require(std::abs(norm - 1) < 1e-9, "star_camera.q_body_from_camera is not a unit");
    fuzz::require(c->fov_min_deg > 0 && c->fov_min_deg < c->fov_max_deg && c->fov_max_deg < 180,
                  "star_camera's field-of-view range is not ordered within 0..180");
  }
  std::ostringstream product;
  flight->write(product);
  return 0;
}
