// fluxgate.gei_evidence: which frame the data's "GEI" is, J2000 or true of date, from the data.
//
// Two independent tests, each made with both frames (gei_frame.hpp):
// 1. The mission's spin_sun_angle_deg (attitude file) against the angle between its
//    spin_axis_gei and the Sun's direction (larmor/geo/sun.hpp, in I) taken into that GEI. The
//    mission computed its angle in its own GEI, so the right frame reproduces it.
// 2. The sunlit flag's eclipse entries and exits (a change of sun_flag between two orbit rows
//    at most max_orbit_step_s apart; its time the middle of the two) against a cylindrical
//    shadow (larmor/geo/sun.hpp) of the orbit in that GEI with the Sun turned into it: the time
//    difference model - mission, in seconds. ELFIN's orbit is near the terminator (the Sun about
//    20 deg from the orbit normal), so an error of the Sun's direction of a tenth of a degree
//    moves the short eclipses by seconds.
// The output `evidence` has one row per frame; `events` one row per eclipse event; the log says
// which frame wins and by how much.
#include <fmt/format.h>

#include <Eigen/Dense>
#include <cmath>
#include <limits>
#include <vector>

#include "gei_frame.hpp"
#include "larmor/geo/earth_rotation.hpp"
#include "larmor/geo/sun.hpp"
#include "larmor/geo/time.hpp"
#include "larmor/sdk.hpp"
#include "larmor/units.hpp"
#include "orbit.hpp"
#include "products.hpp"

namespace larmor_fluxgate {
namespace {

using larmor::Param;
using larmor::units::degree;

inline constexpr TextColumn frame_name{"frame", "", "the GEI hypothesis: j2000 or of_date"};
inline constexpr IntegerColumn attitude_rows{"attitude_rows", "", "attitude rows compared"};
inline constexpr RealColumn spin_sun_rms_deg{"spin_sun_rms_deg", "deg",
                                             "RMS of computed minus mission spin-Sun angle"};
inline constexpr RealColumn spin_sun_mean_deg{"spin_sun_mean_deg", "deg",
                                              "mean of computed minus mission spin-Sun angle"};
inline constexpr RealColumn spin_sun_max_abs_deg{"spin_sun_max_abs_deg", "deg",
                                                 "largest |computed minus mission spin-Sun angle|"};
inline constexpr IntegerColumn eclipse_events{"eclipse_events", "",
                                              "sun_flag changes matched by the shadow model"};
inline constexpr RealColumn eclipse_mean_dt_s{"eclipse_mean_dt_s", "s",
                                              "mean of model minus mission event time"};
inline constexpr RealColumn eclipse_rms_dt_s{"eclipse_rms_dt_s", "s",
                                             "RMS of model minus mission event time"};
inline constexpr RealColumn eclipse_sd_dt_s{
    "eclipse_sd_dt_s", "s",
    "standard deviation of model minus mission event time (the part a "
    "common delay or shadow size does not explain)"};
inline constexpr RealColumn eclipse_max_abs_dt_s{"eclipse_max_abs_dt_s", "s",
                                                 "largest |model minus mission event time|"};
inline const larmor::Schema evidence_schema{
    .name = "fluxgate_gei_evidence",
    .doc = "one row per GEI hypothesis: how well it reproduces the mission's Sun angles",
    .columns = {frame_name, attitude_rows, spin_sun_rms_deg, spin_sun_mean_deg,
                spin_sun_max_abs_deg, eclipse_events, eclipse_mean_dt_s, eclipse_rms_dt_s,
                eclipse_sd_dt_s, eclipse_max_abs_dt_s}};

inline constexpr TextColumn event_utc{"event_utc", "", "the mission's event (middle of the rows)"};
inline constexpr TextColumn event_kind{"event", "", "entry (1 -> 0) or exit (0 -> 1)"};
inline constexpr RealColumn dt_j2000_s{"dt_j2000_s", "s", "model minus mission, GEI = J2000"};
inline constexpr RealColumn dt_of_date_s{"dt_of_date_s", "s",
                                         "model minus mission, GEI = true of date"};
inline const larmor::FlagBit unmatched_flag{
    1u, "unmatched", "no shadow boundary of the model within search_s of the event"};
inline const larmor::Schema events_schema{
    .name = "fluxgate_eclipse_events",
    .doc = "one row per sun_flag change",
    .columns = {event_utc, event_kind, dt_j2000_s, dt_of_date_s},
    .flags = {unmatched_flag}};

class GeiEvidence final : public larmor::Stage {
 public:
  larmor::Input<larmor::Table> orbit{this,
                                     "orbit",
                                     "the GEI orbit with sun_flag",
                                     {t_s, pos_gei_x_km, pos_gei_y_km, pos_gei_z_km, vel_gei_x_kms,
                                      vel_gei_y_kms, vel_gei_z_kms, sun_flag}};
  larmor::Input<larmor::Table> attitude{
      this,
      "attitude",
      "the mission's attitude (spin axis and spin-Sun angle)",
      {t_s, spin_axis_gei_x, spin_axis_gei_y, spin_axis_gei_z, spin_sun_angle_deg}};
  larmor::Output<larmor::Table> evidence{this, "evidence", "one row per GEI hypothesis",
                                         evidence_schema};
  larmor::Output<larmor::Table> events{this, "events", "the eclipse events, both frames",
                                       events_schema};
  Param<double> max_orbit_step{this,
                               {.name = "max_orbit_step_s",
                                .unit = "s",
                                .doc = "a sun_flag change across a longer step is no event",
                                .default_value = 5.0,
                                .min = 0.0}};
  Param<double> search{this,
                       {.name = "search_s",
                        .unit = "s",
                        .doc = "how far from the mission's event the model's boundary is sought",
                        .default_value = 60.0,
                        .min = 1.0}};
  Param<double> shadow_radius{this,
                              {.name = "shadow_radius_km",
                               .unit = "km",
                               .doc = "radius of the cylindrical shadow",
                               .default_value = 6378.137,
                               .min = 0.0}};

  void run(larmor::StageContext& context) override {
    same_epoch(orbit.get(), "orbit", attitude.get(), "attitude");
    const larmor::geo::FlightClock clock(epoch_of(orbit.get(), "orbit"));
    const OrbitTrack track(orbit.get(), max_orbit_step());
    const auto& att = attitude.get();
    const auto att_t = att[t_s];
    double t_first = track.times().empty() ? att_t.front() : track.times().front();
    double t_last = track.times().empty() ? att_t.back() : track.times().back();
    for (std::size_t i = 0; i < att.rows(); ++i)
      if (att.flags()[i] == 0)
        t_first = std::min(t_first, att_t[i]), t_last = std::max(t_last, att_t[i]);
    const larmor::geo::EarthRotation rotation(clock, t_first - 1, t_last + 1, 600.0);
    const GeiFrame frames[2] = {GeiFrame::j2000, GeiFrame::of_date};
    auto sun_in = [&](GeiFrame frame, double t) -> Eigen::Vector3d {
      return gei_to_inertial(rotation, frame, t).transpose() *
             larmor::geo::sun_direction_inertial(clock, t);
    };

    // 1. The spin-Sun angle.
    std::vector<double> differences[2];
    for (std::size_t i = 0; i < att.rows(); ++i) {
      if (att.flags()[i] != 0) continue;
      const Eigen::Vector3d axis =
          Eigen::Vector3d(att[spin_axis_gei_x][i], att[spin_axis_gei_y][i], att[spin_axis_gei_z][i])
              .normalized();
      for (int f = 0; f < 2; ++f) {
        const double angle =
            std::acos(std::clamp(axis.dot(sun_in(frames[f], att_t[i])), -1.0, 1.0));
        differences[f].push_back(angle / degree - att[spin_sun_angle_deg][i]);
      }
    }

    // 2. The eclipse events.
    const auto ot = orbit.get()[t_s];
    const auto flag = orbit.get()[sun_flag];
    const auto oflags = orbit.get().flags();
    std::vector<std::string> when, kind;
    std::vector<double> dt[2];
    std::vector<std::uint32_t> event_flags;
    std::size_t previous = orbit.get().rows();
    for (std::size_t i = 0; i < orbit.get().rows(); ++i) {
      if (oflags[i] != 0) continue;
      if (previous < i && flag[i] != flag[previous] && ot[i] - ot[previous] <= max_orbit_step()) {
        const double t_event = 0.5 * (ot[i] + ot[previous]);
        when.push_back(larmor::geo::format_utc_iso8601(clock.utc(t_event), 1));
        kind.push_back(flag[i] == 0 ? "entry" : "exit");
        bool matched = true;
        for (int f = 0; f < 2; ++f) {
          const auto boundary = shadow_boundary(track, frames[f], t_event, sun_in);
          matched = matched && boundary.has_value();
          dt[f].push_back(boundary ? *boundary - t_event
                                   : std::numeric_limits<double>::quiet_NaN());
        }
        event_flags.push_back(matched ? 0u : unmatched_flag.mask);
      }
      previous = i;
    }

    auto table = evidence.make();
    std::vector<std::string> names;
    std::vector<std::int64_t> rows_compared, events_matched;
    std::vector<double> rms, mean, max_abs, e_mean, e_rms, e_sd, e_max;
    for (int f = 0; f < 2; ++f) {
      names.emplace_back(to_string(frames[f]));
      rows_compared.push_back(static_cast<std::int64_t>(differences[f].size()));
      const auto s = summarise(differences[f]);
      rms.push_back(s.rms), mean.push_back(s.mean), max_abs.push_back(s.max_abs);
      std::vector<double> matched;
      for (std::size_t e = 0; e < dt[f].size(); ++e)
        if (event_flags[e] == 0) matched.push_back(dt[f][e]);
      events_matched.push_back(static_cast<std::int64_t>(matched.size()));
      const auto se = summarise(matched);
      e_mean.push_back(se.mean), e_rms.push_back(se.rms), e_max.push_back(se.max_abs);
      e_sd.push_back(se.sd);
      context.info(
          "GEI = {}: spin-Sun angle minus the mission's: RMS {:.4f} deg, mean {:+.4f}, "
          "max {:.4f} ({} rows); eclipse events model minus mission: mean {:+.2f} s, "
          "RMS {:.2f} s, standard deviation {:.2f} s, max {:.2f} s ({} events)",
          names.back(), s.rms, s.mean, s.max_abs, differences[f].size(), se.mean, se.rms, se.sd,
          se.max_abs, matched.size());
    }
    const int winner = rms[1] < rms[0] ? 1 : 0;
    context.info(
        "the data's GEI is {}: its spin-Sun RMS is {:.4f} deg against {:.4f} deg, its "
        "eclipse times' standard deviation {:.2f} s against {:.2f} s",
        names[winner], rms[winner], rms[1 - winner], e_sd[winner], e_sd[1 - winner]);
    table->set(frame_name, std::move(names));
    table->set(attitude_rows, std::move(rows_compared));
    table->set(spin_sun_rms_deg, std::move(rms));
    table->set(spin_sun_mean_deg, std::move(mean));
    table->set(spin_sun_max_abs_deg, std::move(max_abs));
    table->set(eclipse_events, std::move(events_matched));
    table->set(eclipse_mean_dt_s, std::move(e_mean));
    table->set(eclipse_rms_dt_s, std::move(e_rms));
    table->set(eclipse_sd_dt_s, std::move(e_sd));
    table->set(eclipse_max_abs_dt_s, std::move(e_max));
    table->metadata["winner"] = to_string(frames[winner]);
    evidence.put(std::move(table));

    auto event_table = events.make();
    event_table->set(event_utc, std::move(when));
    event_table->set(event_kind, std::move(kind));
    event_table->set(dt_j2000_s, std::move(dt[0]));
    event_table->set(dt_of_date_s, std::move(dt[1]));
    event_table->set_flags(std::move(event_flags));
    events.put(std::move(event_table));
  }

 private:
  struct Summary {
    double mean = std::numeric_limits<double>::quiet_NaN();
    double rms = std::numeric_limits<double>::quiet_NaN();
    double sd = std::numeric_limits<double>::quiet_NaN();
    double max_abs = std::numeric_limits<double>::quiet_NaN();
  };
  static Summary summarise(const std::vector<double>& values) {
    Summary s;
    if (values.empty()) return s;
    double sum = 0, sum2 = 0, largest = 0;
    for (const double v : values) sum += v, sum2 += v * v, largest = std::max(largest, std::abs(v));
    const double n = static_cast<double>(values.size());
    s.mean = sum / n;
    s.rms = std::sqrt(sum2 / n);
    s.max_abs = largest;
    s.sd = values.size() > 1 ? std::sqrt(std::max(0.0, (sum2 - n * s.mean * s.mean) / (n - 1)))
                             : std::numeric_limits<double>::quiet_NaN();
    return s;
  }

  // The model's shadow boundary nearest t_event within search_s: scanned at 0.25 s, then
  // bisected to 1 ms on the orbit's interpolated positions.
  template <class SunIn>
  std::optional<double> shadow_boundary(const OrbitTrack& track,
                                        GeiFrame frame,
                                        double t_event,
                                        const SunIn& sun_in) const {
    const double radius_m = shadow_radius() * 1e3;
    auto shadowed = [&](double t) -> std::optional<bool> {
      const auto r = track.position_m(t);
      if (!r) return std::nullopt;
      return larmor::geo::in_cylindrical_shadow(*r, sun_in(frame, t), radius_m);
    };
    constexpr double scan_step = 0.25;
    std::optional<double> best;
    for (double offset = 0; offset <= search() && !best; offset += scan_step) {
      for (const double sign : {-1.0, 1.0}) {
        const double a = t_event + sign * offset, b = a + sign * scan_step;
        const auto sa = shadowed(a), sb = shadowed(b);
        if (!sa || !sb || *sa == *sb) continue;
        double lo = std::min(a, b), hi = std::max(a, b);
        const bool lo_state = *shadowed(lo);
        while (hi - lo > 1e-3) {
          const double mid = 0.5 * (lo + hi);
          (*shadowed(mid) == lo_state ? lo : hi) = mid;
        }
        best = 0.5 * (lo + hi);
        break;
      }
    }
    return best;
  }
};

}  // namespace

LARMOR_STAGE(GeiEvidence,
             "fluxgate.gei_evidence",
             "is the data's GEI J2000 or true of date? The mission's spin-Sun angles and eclipse "
             "times against the Sun's direction in both frames");

}  // namespace larmor_fluxgate
