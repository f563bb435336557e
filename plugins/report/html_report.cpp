// report.html: the reduction report, one self-contained HTML page (styles and figures inline,
// nothing fetched) written by the host as `STAGE.html` (a Document product, larmor/document.hpp),
// with every figure beside it as `STAGE.ID.svg` and `STAGE.ID.pdf` for a paper.
//
// The page holds the summary and the comparison of the two instruments (report.summary), the
// current sheets found (the currents family's Sheets, beside the simulator's TruthSheets), the
// run's provenance as the host knows it while the stage runs, and the figures of the thesis's
// Fig. 3-2 to 3-14 drawn by PLplot (figures.hpp). Every input is optional: a figure whose data
// the run lacks is left out, and the page says which and why. Numbers are printed to the
// digits their sigma supports (digits.hpp).

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <optional>
#include <set>
#include <sstream>

#include "digits.hpp"
#include "figures.hpp"
#include "larmor/document.hpp"
#include "larmor/flight/coning.hpp"
#include "larmor/flight/currents.hpp"
#include "larmor/flight/flight.hpp"
#include "larmor/flight/spin.hpp"
#include "larmor/flight/star_attitude.hpp"
#include "larmor/flight/star_camera.hpp"
#include "larmor/geo/fieldmodel.hpp"
#include "larmor/physics/polynomial.hpp"
#include "larmor/sdk.hpp"
#include "larmor/units.hpp"

namespace larmor::report {

// Columns of tables that have no kind of their own: the names their stages write.
namespace columns {
// magnetometer.coning_fit / coning_extrema `residuals`
inline constexpr RealColumn residual_t_mid{"t_mid_s", "s", "spin midpoint"};
inline constexpr RealColumn theta_model{"theta_model_deg", "deg", "theta of the fitted model"};
inline constexpr RealColumn theta_residual{"residual_deg", "deg", "theta minus the model"};
// magnetometer.star_spin_phase `star_spin_phase`
inline constexpr RealColumn star_t{"t_s", "s", "payload time of the maximum"};
inline constexpr RealColumn star_total{"Delta_phi_c_deg", "deg", "star spin phase, total"};
inline constexpr RealColumn magnetometer_total{"magnetometer_Delta_phi_c_deg", "deg",
                                               "magnetometer only, total"};
inline constexpr RealColumn star_delta_phi_c{"Delta_phi_c_corrected_deg", "deg",
                                             "star spin phase, beyond the model"};
inline constexpr RealColumn magnetometer_delta_phi_c{"magnetometer_Delta_phi_c_corrected_deg",
                                                     "deg", "magnetometer only, beyond the model"};
// magnetometer.approximation_error `errors`
inline constexpr RealColumn coning_phase{"coning_phase_deg", "deg", "coning phase"};
inline constexpr RealColumn dBg_peak{"dBg_peak_nT", "nT", "Bg error at the peak"};
inline constexpr RealColumn dBg_mid{"dBg_mid_nT", "nT", "Bg error at the midpoint"};
inline constexpr RealColumn dtheta_peak{"dtheta_peak_deg", "deg", "theta error at the peak"};
inline constexpr RealColumn dtheta_mid{"dtheta_mid_deg", "deg", "theta error at the midpoint"};
// starsensor.detection_scores `bins`
inline constexpr RealColumn V_min{"V_min_mag", "mag", "bin's brightest magnitude"};
inline constexpr RealColumn V_max{"V_max_mag", "mag", "bin's faintest magnitude"};
inline constexpr RealColumn completeness{"completeness", "", "found fraction of unblended"};
inline constexpr IntegerColumn transits{"transits", "", "simulated transits in the bin"};
}  // namespace columns

class HtmlReport final : public Stage {
 public:
  // --- Tables ------------------------------------------------------------------------------
  OptionalInput<Table> summary{this,
                               "summary",
                               "report.summary's summary: quantity, time, source, value, sigma, "
                               "truth and reference per row (printed as a table)",
                               {}};
  OptionalInput<Table> comparison{
      this, "comparison", "report.summary's comparison of the two instruments", {}};
  InputList<Sheets> sheets{this, "sheets",
                           "current sheets found, from any number of currents stages (J(t))", true};
  OptionalInput<TruthSheets> truth_sheets{this, "truth_sheets",
                                          "the simulator's sheets (truth of J(t))"};

  // --- Figures -----------------------------------------------------------------------------
  OptionalInput<PerSpinField> per_spin{
      this,
      "per_spin",
      "per-spin field: theta(t), and the errors against truth",
      {PerSpinField::spin, PerSpinField::t_mid_s, PerSpinField::Bg_nT, PerSpinField::theta_deg}};
  OptionalInput<Table> coning_residuals{
      this,
      "coning_residuals",
      "the coning fit's residuals (model theta per spin)",
      {columns::residual_t_mid, columns::theta_model, columns::theta_residual}};
  OptionalInput<ConingParameters> coning{
      this, "coning", "the coning parameters (caption)", {ConingParameters::status}};
  OptionalInput<ThetaCSeries> theta_c{
      this, "theta_c", "theta_c per spin", {ThetaCSeries::t_mid_s, ThetaCSeries::theta_c}};
  OptionalInput<ThetaCFit> theta_c_fit{
      this, "theta_c_fit", "theta_c's linear fit", {ThetaCFit::theta_c0, ThetaCFit::theta_c_rate}};
  OptionalInput<SpinPhase> spin_phase{
      this,
      "spin_phase",
      "omega_s per spin (magnetometer.spin_phase)",
      {SpinPhase::t_max_s, SpinPhase::omega_s.optional(),
       SpinPhase::omega_s_plus_omega_c.optional(), SpinPhase::delta_phi_c.optional(),
       SpinPhase::delta_phi_c_corrected.optional()}};
  OptionalInput<SpinFit> spin_fit{
      this,
      "spin_fit",
      "the omega_s polynomial",
      {SpinFit::rate, SpinFit::a0, SpinFit::a1.optional(), SpinFit::a2.optional()}};
  OptionalInput<StarAttitudeParameters> star_parameters{
      this,
      "star_parameters",
      "the star sensor's attitude: its omega_s polynomial (ω_s(t))",
      {StarAttitudeParameters::t_ref_s, StarAttitudeParameters::omega_s_a0_deg_per_s,
       StarAttitudeParameters::omega_s_a1_deg_per_s2.optional(),
       StarAttitudeParameters::omega_s_a2_deg_per_s3.optional()}};
  OptionalInput<Table> star_spin_phase{
      this,
      "star_spin_phase",
      "Delta phi_c from both instruments (magnetometer.star_spin_phase)",
      {columns::star_t, columns::star_total, columns::magnetometer_total, columns::star_delta_phi_c,
       columns::magnetometer_delta_phi_c}};
  OptionalInput<StarTransits> transits{this,
                                       "transits",
                                       "the star attitude fit's transit residuals",
                                       {StarTransits::t_s, StarTransits::residual_s}};
  InputList<FieldModel> models{this, "models", "field models to draw along the trajectory", true};
  OptionalInput<Trajectory> trajectory{this, "trajectory", "payload track (for the models)"};
  OptionalInput<FlightMeta> flight{this, "flight", "flight metadata (the clock of the models)"};
  OptionalInput<Table> approximation{this,
                                     "approximation",
                                     "Sandel's approximation errors per coning phase",
                                     {columns::coning_phase, columns::dBg_peak, columns::dBg_mid,
                                      columns::dtheta_peak, columns::dtheta_mid}};
  OptionalInput<TruthSpins> truth_spins{
      this,
      "truth_spins",
      "simulator truth per spin (errors against truth)",
      {TruthSpins::spin, TruthSpins::Bg_mid_nT, TruthSpins::theta_mid_deg}};
  OptionalInput<Table> detection_bins{
      this,
      "detection_bins",
      "star completeness per magnitude (starsensor.detection_scores)",
      {columns::V_min, columns::V_max, columns::completeness, columns::transits}};

  // Not connected: no camera figure and no line about it (a flight without a camera).
  OptionalInput<CameraScores> camera_scores{
      this,
      "camera_scores",
      "the star camera's attitude errors against truth per frame (starsensor.camera_scores): "
      "a figure and a table",
      {CameraScores::frame, CameraScores::t_s, CameraScores::solved, CameraScores::wrong,
       CameraScores::boresight_error_arcsec, CameraScores::roll_error_arcsec}};

  Output<Document> page{this, "page",
                        "the report: one self-contained HTML page, written as STAGE.html, with "
                        "each figure as STAGE.ID.svg and STAGE.ID.pdf"};

  Param<std::string> title{this,
                           {.name = "title",
                            .doc = "the page's heading (default: the pipeline's name)",
                            .optional = true}};
  Param<double> model_step{this,
                           {.name = "model_step_s",
                            .unit = "s",
                            .doc = "time step of the field models along the trajectory",
                            .default_value = 5.0,
                            .min = 0.01}};
  Param<bool> pdf{
      this,
      {.name = "pdf", .doc = "also write each figure as PDF (pdfcairo)", .default_value = true}};

  void run(StageContext& context) override;
};

namespace {

// --- HTML ------------------------------------------------------------------------------------

std::string escape(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  for (char c : text) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

constexpr std::string_view kStyle = R"(
body { font-family: "DejaVu Sans", "Liberation Sans", sans-serif; margin: 2em auto; max-width: 72em;
       padding: 0 1.5em; color: #111; line-height: 1.4; }
h1 { font-size: 1.6em; margin-bottom: 0.2em; }
h2 { font-size: 1.25em; border-bottom: 1px solid #bbb; margin-top: 2em; }
p.lead { color: #444; margin-top: 0; }
nav ul { columns: 3; padding-left: 1.2em; }
table { border-collapse: collapse; font-size: 0.82em; margin: 0.6em 0; }
th, td { border: 1px solid #ccc; padding: 0.15em 0.45em; }
th { background: #eef1f5; text-align: left; position: sticky; top: 0; }
td.num { text-align: right; font-variant-numeric: tabular-nums; white-space: nowrap; }
tr:nth-child(even) td { background: #fafafa; }
.scroll { max-height: 36em; max-width: 100%; overflow: auto; border: 1px solid #ddd;
          display: inline-block; }
figure { margin: 1.5em 0; padding: 0.5em; border: 1px solid #ddd; background: #fff; }
figure svg.plot { width: 100%; height: auto; display: block; }
figcaption { font-size: 0.9em; color: #333; margin-top: 0.4em; }
ul.left-out li { margin: 0.2em 0; }
code { font-size: 0.95em; }
@media print { .scroll { max-height: none; overflow: visible; } figure { break-inside: avoid; } }
)";

// A table of a product: every column, numbers to the precision `precision_for` gives them.
using PrecisionFor = std::function<Precision(const std::string& column, std::size_t row)>;

std::string html_table(const Table& table, const PrecisionFor& precision_for) {
  std::string out = "<div class=\"scroll\"><table>\n<tr>";
  for (const auto& column : table.columns())
    out += "<th>" + escape(column.name) +
           (column.unit.empty() ? "" : " (" + escape(column.unit) + ")") + "</th>";
  const bool flagged = std::any_of(table.flags().begin(), table.flags().end(),
                                   [](std::uint32_t f) { return f != 0; });
  if (flagged) out += "<th>flag</th>";
  out += "</tr>\n";
  for (std::size_t row = 0; row < table.rows(); ++row) {
    out += "<tr>";
    for (const auto& column : table.columns()) {
      if (const auto* reals = std::get_if<std::vector<double>>(&column.data))
        out += "<td class=\"num\">" +
               escape(format_number((*reals)[row], precision_for(column.name, row))) + "</td>";
      else if (const auto* integers = std::get_if<std::vector<std::int64_t>>(&column.data))
        out += fmt::format("<td class=\"num\">{}</td>", (*integers)[row]);
      else
        out += "<td>" + escape(std::get<std::vector<std::string>>(column.data)[row]) + "</td>";
    }
    if (flagged) {
      std::vector<std::string> names;
      for (const auto& bit : table.schema().flags)
        if (table.flags()[row] & bit.mask) names.push_back(bit.name);
      if (names.empty() && table.flags()[row] != 0)
        names.push_back(fmt::format("{}", table.flags()[row]));
      out += "<td>" + escape(fmt::format("{}", fmt::join(names, ", "))) + "</td>";
    }
    out += "</tr>\n";
  }
  return out + "</table></div>\n";
}

double cell(const Table& table, std::string_view column, std::size_t row) {
  if (!table.has_column(column)) return std::nan("");
  const auto& c = table.column(column);
  if (const auto* reals = std::get_if<std::vector<double>>(&c.data)) return (*reals)[row];
  return std::nan("");
}

// The summary: every number of a row in its unit, to the place its sigma supports.
PrecisionFor summary_precision(const Table& table) {
  return [&table](const std::string& column, std::size_t row) -> Precision {
    if (column == "t_s") return {};
    const double magnitude =
        std::max({std::abs(cell(table, "value", row)), std::abs(cell(table, "truth", row)),
                  std::abs(cell(table, "limit", row))},
                 [](double a, double b) { return std::isnan(a) || a < b; });
    return precision_of(cell(table, "sigma", row), magnitude);
  };
}

// The comparison: each instrument's numbers to its own sigma, the difference to the combined
// one, the difference in sigmas to tenths, the truth to the finer of the two.
PrecisionFor comparison_precision(const Table& table) {
  return [&table](const std::string& column, std::size_t row) -> Precision {
    const double m_sigma = cell(table, "magnetometer_sigma", row);
    const double s_sigma = cell(table, "starsensor_sigma", row);
    const double size = std::max(std::abs(cell(table, "magnetometer_value", row)),
                                 std::abs(cell(table, "starsensor_value", row)));
    if (column.starts_with("magnetometer_") || column == "reference_magnetometer")
      return precision_of(m_sigma, size);
    if (column.starts_with("starsensor_") || column == "reference_starsensor")
      return precision_of(s_sigma, size);
    if (column == "magnetometer_minus_starsensor" || column == "sigma_difference")
      return precision_of(cell(table, "sigma_difference", row), size);
    if (column == "difference_in_sigmas") return precision_of(1.0, 1.0);
    if (column == "truth") {
      const double finer = std::isfinite(m_sigma) && std::isfinite(s_sigma)
                               ? std::min(m_sigma, s_sigma)
                               : (std::isfinite(m_sigma) ? m_sigma : s_sigma);
      return precision_of(finer, size);
    }
    return {};
  };
}

// Sheets: each time and J to its own sigma.
PrecisionFor sheets_precision(const Table& table) {
  return [&table](const std::string& column, std::size_t row) -> Precision {
    const std::string sigma_name = "sigma_" + column;
    if (column.starts_with("sigma_"))
      return precision_of(cell(table, column, row), cell(table, column.substr(6), row));
    if (table.has_column(sigma_name))
      return precision_of(cell(table, sigma_name, row), cell(table, column, row));
    return {};
  };
}

PrecisionFor plain_precision() {
  return [](const std::string&, std::size_t) { return Precision{}; };
}

// --- Figures -----------------------------------------------------------------------------------

// What one figure builder gives: a figure, or why there is none.
struct Built {
  std::optional<Figure> figure;
  std::string left_out;            // why, when no figure
  std::vector<std::string> notes;  // parts of the figure left out, and why
};

Built left_out(std::string why) {
  return {std::nullopt, std::move(why), {}};
}

Series series(std::string label,
              std::vector<double> x,
              std::vector<double> y,
              int colour,
              Mark mark = Mark::line) {
  return {std::move(label), std::move(x), std::move(y), mark, colour, false};
}

std::vector<double> copy(std::span<const double> values) {
  return {values.begin(), values.end()};
}

const std::string kTime = "flight time t (s)";
constexpr std::size_t kMaxScatterPoints = 5000;

}  // namespace

namespace {

Built theta_figure(const PerSpinField* per_spin,
                   const Table* residuals,
                   const ConingParameters* coning) {
  if (per_spin == nullptr || per_spin->rows() == 0)
    return left_out("θ(t) with the coning fit: no per-spin field (input per_spin)");
  Figure f{.id = "theta",
           .title = "Spin-axis angle θ to the field, per spin, with the coning fit",
           .caption =
               "θ from the per-spin inversion (points) and the coning fit's model θ "
               "(line); below, θ minus the model.",
           .x_label = kTime,
           .panels = {}};
  if (coning != nullptr && coning->rows() > 0 &&
      coning->value(ConingParameters::status) == coning_status::upper_limit)
    f.caption += " The coning is not measurable (an upper limit): the fit is the trend.";
  Panel theta{.y_label = "θ (deg)", .series = {}};
  theta.series.push_back(series("per spin", copy((*per_spin)[PerSpinField::t_mid_s]),
                                copy((*per_spin)[PerSpinField::theta_deg]), 1, Mark::points));
  Built built;
  if (residuals != nullptr && residuals->rows() > 0) {
    theta.series.push_back(series("coning fit", copy((*residuals)[columns::residual_t_mid]),
                                  copy((*residuals)[columns::theta_model]), 2));
    f.panels.push_back(std::move(theta));
    f.panels.push_back(
        {.y_label = "θ − fit (deg)",
         .series = {series("", copy((*residuals)[columns::residual_t_mid]),
                           copy((*residuals)[columns::theta_residual]), 0, Mark::points)}});
  } else {
    f.panels.push_back(std::move(theta));
    built.notes.push_back(
        "θ(t): the coning fit's line and residuals are left out: no "
        "coning residuals (input coning_residuals)");
  }
  built.figure = std::move(f);
  return built;
}

Built theta_c_figure(const ThetaCSeries* series_in, const ThetaCFit* fit) {
  if (series_in == nullptr || series_in->rows() == 0)
    return left_out("θ_c(t): no θ_c series (input theta_c)");
  const auto t = copy((*series_in)[ThetaCSeries::t_mid_s]);
  Figure f{.id = "theta_c",
           .title = "Angle θ_c from the coning center C to the field, per spin",
           .caption =
               "θ_c with the coning removed (points) and its linear fit (line); cf. the thesis's "
               "Fig. 3-7.",
           .x_label = kTime,
           .panels = {}};
  Panel p{.y_label = "θ_c (deg)", .series = {}};
  p.series.push_back(
      series("per spin", t, copy((*series_in)[ThetaCSeries::theta_c]), 1, Mark::points));
  Built built;
  if (fit != nullptr && fit->rows() > 0) {
    const double c0 = fit->value(ThetaCFit::theta_c0), rate = fit->value(ThetaCFit::theta_c_rate);
    const auto [low, high] = std::minmax_element(t.begin(), t.end());
    p.series.push_back(
        series("linear fit", {*low, *high}, {c0 + rate * *low, c0 + rate * *high}, 2));
  } else {
    built.notes.push_back("θ_c(t): the linear fit is left out: no fit (input theta_c_fit)");
  }
  f.panels.push_back(std::move(p));
  built.figure = std::move(f);
  return built;
}

// A spin-rate polynomial sum c_i (t - t_ref)^i; a missing coefficient is zero.
double polynomial_at(const std::vector<double>& c, double t_ref, double t) {
  double value = 0, power = 1;
  for (double coefficient : c) {
    value += coefficient * power;
    power *= t - t_ref;
  }
  return value;
}

Built omega_s_figure(const SpinPhase* phase,
                     const SpinFit* fit,
                     const StarAttitudeParameters* star) {
  if (phase == nullptr || phase->rows() == 0)
    return left_out("ω_s(t) and its residual: no spin phase (input spin_phase)");
  // The fit is of omega_s, or of omega_s + omega_c where the coning is not measurable.
  const bool sum = fit != nullptr && fit->rows() > 0 &&
                   fit->value(SpinFit::rate) == spin_rate::omega_s_plus_omega_c;
  const auto& key = sum ? SpinPhase::omega_s_plus_omega_c : SpinPhase::omega_s;
  if (!phase->has(key))
    return left_out(fmt::format("ω_s(t): the spin phase has no column {}", key.name));
  const std::string name = sum ? "ω_s + ω_c" : "ω_s";
  const auto t = copy((*phase)[SpinPhase::t_max_s]);
  const auto rate = copy((*phase)[key]);
  Figure f{.id = "omega_s",
           .title = fmt::format("Spin rate {} per spin, with its polynomial fit", name),
           .caption = fmt::format(
               "{} from consecutive maxima (points) and the magnetometer's fitted polynomial "
               "(line), with the star sensor's spin rate (dashed) where it has one; below, "
               "each minus the magnetometer's fit; cf. the thesis's Fig. 3-12.",
               name),
           .x_label = kTime,
           .panels = {}};
  Panel p{.y_label = name + " (deg/s)", .series = {}};
  p.series.push_back(series("per spin", t, rate, 1, Mark::points));
  Built built;
  if (fit == nullptr || fit->rows() == 0) {
    f.panels.push_back(std::move(p));
    built.notes.push_back(
        "ω_s(t): the fit and the residual are left out: no spin fit (input spin_fit)");
    built.figure = std::move(f);
    return built;
  }
  std::vector<double> c{fit->value(SpinFit::a0)};
  c.push_back(fit->has(SpinFit::a1) ? fit->value(SpinFit::a1) : 0.0);
  c.push_back(fit->has(SpinFit::a2) ? fit->value(SpinFit::a2) : 0.0);
  for (double& v : c)
    if (!std::isfinite(v)) v = 0;  // a degree the fit did not use
  std::vector<double> model(t.size()), residual(t.size());
  for (std::size_t i = 0; i < t.size(); ++i) {
    model[i] = polynomial_at(c, 0.0, t[i]);  // SpinFit: omega_s(t) = a0 + a1 t + a2 t^2
    residual[i] = rate[i] - model[i];
  }
  p.series.push_back(series("magnetometer fit", t, model, 2));
  Panel r{.y_label = name + " − fit (deg/s)", .series = {}};
  r.series.push_back(series("", t, residual, 0, Mark::points));
  // The star sensor's omega_s (the inertial spin rate; not comparable to omega_s + omega_c).
  if (star != nullptr && star->rows() > 0 && !sum &&
      std::isfinite(star->value(StarAttitudeParameters::omega_s_a0_deg_per_s))) {
    std::vector<double> s{star->value(StarAttitudeParameters::omega_s_a0_deg_per_s)};
    if (star->has(StarAttitudeParameters::omega_s_a1_deg_per_s2))
      s.push_back(star->value(StarAttitudeParameters::omega_s_a1_deg_per_s2));
    if (star->has(StarAttitudeParameters::omega_s_a2_deg_per_s3))
      s.push_back(star->value(StarAttitudeParameters::omega_s_a2_deg_per_s3));
    for (double& v : s)
      if (!std::isfinite(v)) v = 0;
    const double t_ref = star->value(StarAttitudeParameters::t_ref_s);
    std::vector<double> star_rate(t.size()), star_minus_fit(t.size());
    for (std::size_t i = 0; i < t.size(); ++i) {
      star_rate[i] = polynomial_at(s, t_ref, t[i]);
      star_minus_fit[i] = star_rate[i] - model[i];
    }
    auto dashed = series("star sensor", t, star_rate, 3);
    dashed.dashed = true;
    p.series.push_back(dashed);
    dashed = series("", t, star_minus_fit, 3);
    dashed.dashed = true;
    r.series.push_back(std::move(dashed));
  } else {
    built.notes.push_back(
        sum ? "ω_s(t): the star sensor's spin rate is not drawn: the magnetometer fits ω_s + ω_c "
              "(no measurable coning)"
            : "ω_s(t): the star sensor's spin rate is not drawn: no star attitude (input "
              "star_parameters)");
  }
  f.panels.push_back(std::move(p));
  f.panels.push_back(std::move(r));
  built.figure = std::move(f);
  return built;
}

Built delta_phi_c_figure(const Table* star, const SpinPhase* phase) {
  Figure f{.id = "delta_phi_c",
           .title = "Change Δφ_c of the field's azimuth about C",
           .caption =
               "Δφ_c from the star sensor's spin phase and from the magnetometer alone "
               "(whose fitted spin rate absorbs a slow change), both zero at the "
               "reference time: the total change (cf. the thesis's Fig. 3-8, magnetometer, "
               "and 3-11, star sensor), and below, the change beyond the model's normal "
               "change along the trajectory (eq. 3-24; cf. Fig. 3-14).",
           .x_label = kTime,
           .panels = {}};
  Panel total{.y_label = "Δφ_c (deg)", .series = {}};
  Panel beyond{.y_label = "Δφ_c − model (deg)", .series = {}};
  Built built;
  if (star != nullptr && star->rows() > 0) {
    const auto t = copy((*star)[columns::star_t]);
    total.series.push_back(series("star sensor", t, copy((*star)[columns::star_total]), 1));
    total.series.push_back(
        series("magnetometer only", t, copy((*star)[columns::magnetometer_total]), 2));
    beyond.series.push_back(series("", t, copy((*star)[columns::star_delta_phi_c]), 1));
    beyond.series.push_back(series("", t, copy((*star)[columns::magnetometer_delta_phi_c]), 2));
  } else if (phase != nullptr && phase->rows() > 0 && phase->has(SpinPhase::delta_phi_c) &&
             phase->has(SpinPhase::delta_phi_c_corrected)) {
    const auto t = copy((*phase)[SpinPhase::t_max_s]);
    total.series.push_back(
        series("magnetometer only", t, copy((*phase)[SpinPhase::delta_phi_c]), 2));
    beyond.series.push_back(series("", t, copy((*phase)[SpinPhase::delta_phi_c_corrected]), 2));
    built.notes.push_back(
        "Δφ_c: the star sensor's curve is left out: no star spin phase "
        "(input star_spin_phase, or no star attitude)");
  } else {
    return left_out(
        "Δφ_c from both instruments: no star spin phase (input star_spin_phase) "
        "and no magnetometer spin phase (input spin_phase)");
  }
  f.panels.push_back(std::move(total));
  f.panels.push_back(std::move(beyond));
  built.figure = std::move(f);
  return built;
}

// J(t) as steps: zero outside each sheet, J inside.
void add_steps(
    std::vector<double>& x, std::vector<double>& y, double enter, double exit, double J) {
  if (!std::isfinite(enter) || !std::isfinite(exit) || !std::isfinite(J)) return;
  x.insert(x.end(), {enter, enter, exit, exit});
  y.insert(y.end(), {0.0, J, J, 0.0});
}

Built currents_figure(const InputList<Sheets>& sheets, const TruthSheets* truth) {
  if (sheets.size() == 0 && (truth == nullptr || truth->rows() == 0))
    return left_out(
        "J(t): no current sheets (input sheets) and no true sheets "
        "(input truth_sheets)");
  const double scale = 1e6;  // A/m^2 -> uA/m^2
  Figure f{.id = "currents",
           .title = "Field-aligned current density J of the sheets crossed, positive upward",
           .caption =
               "Each source's sheets as steps (J inside a sheet, zero outside); dashed: "
               "the simulator's sheets. Flagged sheets (J undetermined) are not drawn.",
           .x_label = kTime,
           .panels = {}};
  Panel p{.y_label = "J (µA/m²)", .series = {}};
  Built built;
  std::map<std::string, std::pair<std::vector<double>, std::vector<double>>> by_source;
  std::vector<std::string> order;
  for (std::size_t k = 0; k < sheets.size(); ++k) {
    const auto& table = sheets[k];
    const auto source = table[Sheets::source];
    const auto enter = table[Sheets::t_enter_s], exit = table[Sheets::t_exit_s];
    const auto J = table[Sheets::J_A_per_m2];
    for (std::size_t i = 0; i < table.rows(); ++i) {
      const std::string name = source[i].empty() ? sheets.source(k) : source[i];
      if (!by_source.count(name)) order.push_back(name);
      auto& [x, y] = by_source[name];
      const std::uint32_t undetermined = sheet_flag::along_field | sheet_flag::not_converged;
      if (table.flags().size() > i && (table.flags()[i] & undetermined)) continue;
      add_steps(x, y, enter[i], exit[i], J[i] * scale);
    }
  }
  int colour = 1;
  for (const auto& name : order) {
    auto& [x, y] = by_source[name];
    if (x.empty()) {
      built.notes.push_back(fmt::format("J(t): source {} has no sheet with a determined J", name));
      continue;
    }
    p.series.push_back(series(name, x, y, colour++));
  }
  if (truth != nullptr && truth->rows() > 0) {
    std::vector<double> x, y;
    const auto enter = (*truth)[TruthSheets::t_enter_s], exit = (*truth)[TruthSheets::t_exit_s];
    const auto J = (*truth)[TruthSheets::J_A_per_m2];
    for (std::size_t i = 0; i < truth->rows(); ++i)
      add_steps(x, y, enter[i], exit[i], J[i] * scale);
    auto s = series("truth", x, y, 0);
    s.dashed = true;
    p.series.push_back(std::move(s));
  } else {
    built.notes.push_back("J(t): no truth drawn: no true sheets (input truth_sheets)");
  }
  if (sheets.size() == 0)
    built.notes.push_back("J(t): only the truth is drawn: no sheets found (input sheets)");
  if (p.series.empty()) return left_out("J(t): no sheet with a determined J in any source");
  f.panels.push_back(std::move(p));
  built.figure = std::move(f);
  return built;
}

Built star_residuals_figure(const StarTransits* transits) {
  if (transits == nullptr || transits->rows() == 0)
    return left_out(
        "star-sensor residuals: no transits of a star attitude fit "
        "(input transits, or no star data)");
  const auto t = (*transits)[StarTransits::t_s];
  const auto r = (*transits)[StarTransits::residual_s];
  std::size_t used = 0;
  for (std::size_t i = 0; i < transits->rows(); ++i) used += std::isfinite(r[i]) ? 1 : 0;
  if (used == 0) return left_out("star-sensor residuals: no transit was used by the fit");
  // Tens of thousands of points make a page of megabytes and show no more: every k-th is drawn
  // (said in the caption); the spread and any trend stay visible.
  const std::size_t stride = (used + kMaxScatterPoints - 1) / kMaxScatterPoints;
  std::vector<double> x, y;
  for (std::size_t i = 0, k = 0; i < transits->rows(); ++i) {
    if (!std::isfinite(r[i])) continue;
    if (k++ % stride != 0) continue;
    x.push_back(t[i]);
    y.push_back(r[i] * 1e6);
  }
  Figure f{.id = "star_residuals",
           .title = "Star-sensor transit times: observed minus fitted",
           .caption = stride == 1 ? fmt::format("All {} transits used by the attitude fit.", used)
                                  : fmt::format("Every {}th of the {} transits used by the "
                                                "attitude fit ({} drawn).",
                                                stride, used, x.size()),
           .x_label = kTime,
           .panels = {{.y_label = "residual (µs)",
                       .series = {series("", std::move(x), std::move(y), 1, Mark::points)}}}};
  return {std::move(f), {}, {}};
}

double wrap_180(double deg) {
  return std::remainder(deg, 360.0);
}

Built field_models_figure(const InputList<FieldModel>& models,
                          const Trajectory* trajectory,
                          const FlightMeta* flight,
                          double step_s,
                          StageContext& context) {
  if (models.size() == 0)
    return left_out("field models along the trajectory: no model (input models)");
  if (trajectory == nullptr || trajectory->rows() < 2)
    return left_out("field models along the trajectory: no trajectory (input trajectory)");
  if (flight == nullptr)
    return left_out("field models along the trajectory: no flight metadata (input flight)");
  const double first = trajectory->first_time_s(), last = trajectory->last_time_s();
  const auto rows = static_cast<std::size_t>(std::floor((last - first) / step_s)) + 1;
  std::vector<double> t(rows);
  std::vector<geo::Geodetic> where(rows);
  for (std::size_t k = 0; k < rows; ++k) {
    t[k] = std::min(first + static_cast<double>(k) * step_s, last);
    where[k] = trajectory->geodetic_at(t[k]);
  }
  struct Track {
    std::string name;
    std::vector<double> F, I, D;
  };
  std::vector<Track> tracks;
  trajectory->warn_interpolation_across_gaps(context, first, last,
                                             "the field-model figure's samples");
  const auto clock = flight->clock();
  for (std::size_t m = 0; m < models.size(); ++m) {
    const FlightField field(models[m], clock, first, last, context);
    Track track{fmt::format("{} ({})", models.source(m), models[m].info().name), {}, {}, {}};
    for (std::size_t k = 0; k < rows; ++k) {
      const Eigen::Vector3d b = field.at(t[k], where[k]).field.ned_nT;
      track.F.push_back(b.norm());
      track.I.push_back(std::atan2(b.z(), std::hypot(b.x(), b.y())) / units::degree);
      track.D.push_back(std::atan2(b.y(), b.x()) / units::degree);
    }
    tracks.push_back(std::move(track));
  }
  Figure f{.id = "field_models",
           .title = "The field models along the trajectory",
           .caption =
               "Total field F, and each model's F, inclination I and declination D "
               "minus the first model's (" +
               tracks.front().name + ").",
           .x_label = kTime,
           .panels = {}};
  Panel F{.y_label = "F (nT)", .series = {}};
  for (std::size_t m = 0; m < tracks.size(); ++m)
    F.series.push_back(series(tracks[m].name, t, tracks[m].F, static_cast<int>(m) + 1));
  f.panels.push_back(std::move(F));
  if (tracks.size() == 1) {
    f.caption = "Total field F, inclination I and declination D of " + tracks.front().name + ".";
    f.panels.push_back({.y_label = "I (deg)", .series = {series("", t, tracks[0].I, 1)}});
    f.panels.push_back({.y_label = "D (deg)", .series = {series("", t, tracks[0].D, 1)}});
  } else {
    Panel dF{.y_label = "ΔF (nT)", .series = {}};
    Panel dI{.y_label = "ΔI (deg)", .series = {}};
    Panel dD{.y_label = "ΔD (deg)", .series = {}};
    for (std::size_t m = 1; m < tracks.size(); ++m) {
      std::vector<double> a(rows), b(rows), c(rows);
      for (std::size_t k = 0; k < rows; ++k) {
        a[k] = tracks[m].F[k] - tracks[0].F[k];
        b[k] = tracks[m].I[k] - tracks[0].I[k];
        c[k] = wrap_180(tracks[m].D[k] - tracks[0].D[k]);
      }
      const int colour = static_cast<int>(m) + 1;
      dF.series.push_back(series("", t, a, colour));
      dI.series.push_back(series("", t, b, colour));
      dD.series.push_back(series("", t, c, colour));
    }
    f.panels.push_back(std::move(dF));
    f.panels.push_back(std::move(dI));
    f.panels.push_back(std::move(dD));
  }
  return {std::move(f), {}, {}};
}

Built approximation_figure(const Table* errors) {
  if (errors == nullptr || errors->rows() == 0)
    return left_out(
        "approximation error against coning phase: no table (input approximation, "
        "or no measurable coning)");
  const auto phase = copy((*errors)[columns::coning_phase]);
  Figure f{.id = "approximation_error",
           .title = "Approximation error of the no-coning inversion against coning phase",
           .caption =
               "Inverted minus true Bg and θ for the flight's own bias, field, coning and "
               "spin (Sandel's method), at the peak of f and at the spin midpoint (the same in "
               "Bg for a steady field, so one line hides the other).",
           .x_label = "coning phase (deg)",
           .panels = {}};
  f.panels.push_back(
      {.y_label = "ΔBg (nT)",
       .series = {series("at the peak", phase, copy((*errors)[columns::dBg_peak]), 1),
                  series("at the midpoint", phase, copy((*errors)[columns::dBg_mid]), 2)}});
  f.panels.push_back({.y_label = "Δθ (deg)",
                      .series = {series("", phase, copy((*errors)[columns::dtheta_peak]), 1),
                                 series("", phase, copy((*errors)[columns::dtheta_mid]), 2)}});
  return {std::move(f), {}, {}};
}

Built truth_errors_figure(const PerSpinField* per_spin, const TruthSpins* truth) {
  if (truth == nullptr || truth->rows() == 0)
    return left_out("errors against truth: no truth (input truth_spins; a real flight has none)");
  if (per_spin == nullptr || per_spin->rows() == 0)
    return left_out("errors against truth: no per-spin field (input per_spin)");
  std::map<std::int64_t, std::size_t> truth_row;
  const auto truth_spin = (*truth)[TruthSpins::spin];
  for (std::size_t i = 0; i < truth_spin.size(); ++i) truth_row[truth_spin[i]] = i;
  const auto spin = (*per_spin)[PerSpinField::spin];
  const auto t = (*per_spin)[PerSpinField::t_mid_s];
  const auto Bg = (*per_spin)[PerSpinField::Bg_nT];
  const auto theta = (*per_spin)[PerSpinField::theta_deg];
  const auto true_Bg = (*truth)[TruthSpins::Bg_mid_nT];
  const auto true_theta = (*truth)[TruthSpins::theta_mid_deg];
  std::vector<double> x, dBg, dtheta;
  for (std::size_t i = 0; i < per_spin->rows(); ++i) {
    const auto found = truth_row.find(spin[i]);
    if (found == truth_row.end()) continue;
    x.push_back(t[i]);
    dBg.push_back(Bg[i] - true_Bg[found->second]);
    dtheta.push_back(theta[i] - true_theta[found->second]);
  }
  if (x.empty()) return left_out("errors against truth: no spin of the reduction is in the truth");
  Figure f{.id = "truth_errors",
           .title = "Per-spin field against the simulator's truth",
           .caption = fmt::format("Inverted minus true Bg and θ at the spin midpoint, {} spins "
                                  "joined on the spin counter.",
                                  x.size()),
           .x_label = kTime,
           .panels = {}};
  f.panels.push_back(
      {.y_label = "Bg − truth (nT)", .series = {series("", x, dBg, 1, Mark::points)}});
  f.panels.push_back(
      {.y_label = "θ − truth (deg)", .series = {series("", x, dtheta, 1, Mark::points)}});
  return {std::move(f), {}, {}};
}

Built completeness_figure(const Table* bins) {
  if (bins == nullptr || bins->rows() == 0)
    return left_out(
        "star completeness per magnitude: no detection scores (input "
        "detection_bins; needs the raw star stream and its truth)");
  const auto low = (*bins)[columns::V_min], high = (*bins)[columns::V_max];
  const auto found = (*bins)[columns::completeness];
  const auto count = (*bins)[columns::transits];
  std::vector<double> x, y;
  for (std::size_t i = 0; i < bins->rows(); ++i) {
    if (count[i] == 0) continue;  // a bin without stars says nothing
    x.insert(x.end(), {low[i], high[i]});
    y.insert(y.end(), {found[i], found[i]});
  }
  if (x.empty()) return left_out("star completeness per magnitude: no bin holds a transit");
  Figure f{.id = "star_completeness",
           .title = "Star detection completeness per magnitude bin",
           .caption =
               "Fraction of the simulated unblended transits the pulse detection found, "
               "per bin of catalogue V magnitude (bins without transits left out).",
           .x_label = "V magnitude (mag)",
           .panels = {{.y_label = "completeness (fraction)", .series = {series("", x, y, 1)}}}};
  return {std::move(f), {}, {}};
}

// The star camera's attitude errors against truth over time (starsensor.camera_scores).
Built camera_errors_figure(const CameraScores& scores) {
  if (scores.rows() == 0)
    return left_out("star camera errors against truth: no frame with truth (input camera_scores)");
  const auto t = scores[CameraScores::t_s];
  const auto solved = scores[CameraScores::solved];
  const auto wrong = scores[CameraScores::wrong];
  const auto boresight = scores[CameraScores::boresight_error_arcsec];
  const auto roll = scores[CameraScores::roll_error_arcsec];
  std::vector<double> x, bore, rolls, wrong_x, wrong_bore;
  std::size_t unsolved = 0;
  for (std::size_t i = 0; i < scores.rows(); ++i) {
    if (solved[i] != 1) {
      ++unsolved;
      continue;
    }
    if (wrong[i] == 1) {  // drawn apart: a wrong match would squash the scale of the others
      wrong_x.push_back(t[i]);
      wrong_bore.push_back(boresight[i]);
      continue;
    }
    x.push_back(t[i]);
    bore.push_back(boresight[i]);
    rolls.push_back(roll[i]);
  }
  if (x.empty())
    return left_out(
        "star camera errors against truth: no frame solved right (input camera_scores)");
  Figure f{.id = "camera_errors",
           .title = "Star camera attitude against the simulator's truth",
           .caption = fmt::format(
               "Per frame: the angle between the solved and the true boresight, and the solved "
               "minus the true rotation about it, {} frames solved right, {} wrong (not drawn), "
               "{} not solved.",
               x.size(), wrong_x.size(), unsolved),
           .x_label = kTime,
           .panels = {}};
  f.panels.push_back(
      {.y_label = "boresight error (arcsec)", .series = {series("", x, bore, 1, Mark::points)}});
  f.panels.push_back(
      {.y_label = "roll error (arcsec)", .series = {series("", x, rolls, 2, Mark::points)}});
  return {std::move(f), {}, {}};
}

// The camera's scores in one small table: frames, solved and wrong, the error quantiles.
std::string camera_table_html(const CameraScores& scores) {
  const auto solved = scores[CameraScores::solved];
  const auto wrong = scores[CameraScores::wrong];
  const auto boresight = scores[CameraScores::boresight_error_arcsec];
  const auto roll = scores[CameraScores::roll_error_arcsec];
  std::vector<double> bore, rolls;
  std::size_t solved_count = 0, wrong_count = 0;
  for (std::size_t i = 0; i < scores.rows(); ++i) {
    if (solved[i] != 1) continue;
    ++solved_count;
    if (wrong[i] == 1) {
      ++wrong_count;
      continue;
    }
    bore.push_back(boresight[i]);
    rolls.push_back(std::abs(roll[i]));
  }
  const auto quantile = [](std::vector<double> v, double p) {
    if (v.empty()) return std::string("—");
    std::sort(v.begin(), v.end());
    return fmt::format("{:.2f}",
                       v[static_cast<std::size_t>(p * static_cast<double>(v.size() - 1))]);
  };
  return fmt::format(
      "<table class=\"camera\">\n<tr><th>frames</th><th>solved</th><th>wrong</th><th>boresight "
      "error, median (arcsec)</th><th>boresight error, 95 % (arcsec)</th><th>|roll error|, "
      "median (arcsec)</th><th>|roll error|, 95 % (arcsec)</th></tr>\n<tr><td>{}</td><td>{}</td>"
      "<td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>\n</table>\n",
      scores.rows(), solved_count, wrong_count, quantile(bore, 0.5), quantile(bore, 0.95),
      quantile(rolls, 0.5), quantile(rolls, 0.95));
}

// A series without one finite point would draw nothing, silently: it is dropped and named; a
// figure with a panel left empty is left out.
void drop_empty_series(Built& built) {
  if (!built.figure) return;
  auto& f = *built.figure;
  for (auto& panel : f.panels) {
    std::erase_if(panel.series, [&](const Series& s) {
      for (std::size_t i = 0; i < std::min(s.x.size(), s.y.size()); ++i)
        if (std::isfinite(s.x[i]) && std::isfinite(s.y[i])) return false;
      built.notes.push_back(
          fmt::format("{}: the series '{}' of the panel '{}' has no finite "
                      "value and is not drawn",
                      f.title, s.label.empty() ? "(unnamed)" : s.label, panel.y_label));
      return true;
    });
    if (panel.series.empty()) {
      built.left_out =
          fmt::format("{}: the panel '{}' has no finite value to draw", f.title, panel.y_label);
      built.figure.reset();
      return;
    }
  }
}

std::string provenance_html(const RunProvenance& p) {
  if (!p.known) return "<p>No run provenance: the stage ran outside a pipeline run.</p>\n";
  std::string out = "<table>\n";
  const auto row = [&](std::string_view name, const std::string& value) {
    out += "<tr><th>" + escape(name) + "</th><td>" + escape(value) + "</td></tr>\n";
  };
  row("pipeline", p.pipeline_name + " (" + p.pipeline_file + ")");
  row("pipeline SHA-256", p.pipeline_sha256);
  row("overrides", p.overrides.empty() ? "none" : fmt::format("{}", fmt::join(p.overrides, " ")));
  row("larmor", p.larmor_version);
  row("SDK ABI tag", p.sdk_abi_tag);
  // The page is a product: byte-identical for the same pipeline, inputs and seeds, so it names
  // no wall-clock time; when the run started and finished is in provenance.json beside it.
  row("when", "provenance.json in the run folder (started_utc, finished_utc)");
  out +=
      "</table>\n<h3>Stages</h3>\n<div class=\"scroll\"><table>\n<tr><th>stage</th><th>type</th>"
      "<th>plugin</th><th>version</th></tr>\n";
  for (const auto& s : p.stages)
    out += "<tr><td>" + escape(s.id) + "</td><td>" + escape(s.type) + "</td><td>" +
           escape(s.plugin) + "</td><td>" + escape(s.plugin_version) + "</td></tr>\n";
  out += "</table></div>\n<h3>Input files</h3>\n";
  if (p.input_files.empty()) {
    out += "<p>No input file was recorded.</p>\n";
  } else {
    out += "<div class=\"scroll\"><table>\n<tr><th>file</th><th>SHA-256</th></tr>\n";
    for (const auto& f : p.input_files)
      out += "<tr><td>" + escape(f.path) + "</td><td><code>" +
             escape(f.sha256.empty() ? "(unreadable)" : f.sha256) + "</code></td></tr>\n";
    out += "</table></div>\n";
  }
  out += "<h3>Libraries</h3>\n<table>\n";
  for (const auto& [name, version] : p.libraries) row(name, version);
  row("PLplot (the figures)", plplot_version());
  return out + "</table>\n";
}

}  // namespace

void HtmlReport::run(StageContext& context) {
  const auto begin = std::chrono::steady_clock::now();
  const RunProvenance provenance = context.run_provenance();
  const std::string heading =
      title.get().value_or(provenance.known ? "Larmor reduction report: " + provenance.pipeline_name
                                            : std::string("Larmor reduction report"));

  std::vector<Built> built;
  built.push_back(theta_figure(per_spin.get(), coning_residuals.get(), coning.get()));
  built.push_back(theta_c_figure(theta_c.get(), theta_c_fit.get()));
  built.push_back(omega_s_figure(spin_phase.get(), spin_fit.get(), star_parameters.get()));
  built.push_back(delta_phi_c_figure(star_spin_phase.get(), spin_phase.get()));
  built.push_back(currents_figure(sheets, truth_sheets.get()));
  built.push_back(star_residuals_figure(transits.get()));
  built.push_back(
      field_models_figure(models, trajectory.get(), flight.get(), model_step(), context));
  built.push_back(approximation_figure(approximation.get()));
  built.push_back(truth_errors_figure(per_spin.get(), truth_spins.get()));
  built.push_back(completeness_figure(detection_bins.get()));
  if (const auto* scores = camera_scores.get()) built.push_back(camera_errors_figure(*scores));

  auto document = std::make_shared<Document>("html");
  std::vector<std::string> missing;  // every figure or part left out, and why
  std::string figures_html;
  int number = 0;
  for (auto& b : built) {
    drop_empty_series(b);
    for (auto& note : b.notes) missing.push_back(std::move(note));
    if (!b.figure) {
      missing.push_back(std::move(b.left_out));
      continue;
    }
    const Figure& f = *b.figure;
    ++number;
    const auto figure_begin = std::chrono::steady_clock::now();
    const std::string svg = render(f, Format::svg);
    document->add_file(f.id + ".svg", svg);
    std::string files = fmt::format("<code>{}.svg</code>", f.id);
    if (pdf()) {
      document->add_file(f.id + ".pdf", render(f, Format::pdf));
      files += fmt::format(", <code>{}.pdf</code>", f.id);
    }
    context.debug(
        "figure {}: {:.3f} s", f.id,
        std::chrono::duration<double>(std::chrono::steady_clock::now() - figure_begin).count());
    std::string labels;
    for (const auto& label : f.axis_labels()) labels += (labels.empty() ? "" : "|") + label;
    figures_html += fmt::format(
        "<figure id=\"fig-{0}\" data-axis-labels=\"{1}\">\n<span id=\"{0}-title\" "
        "hidden>{2}</span>\n{3}\n"
        "<figcaption><b>Figure {4}.</b> {5} Files beside this page: {6} (prefixed with the "
        "stage's name).</figcaption>\n</figure>\n",
        f.id, escape(labels), escape(f.title), inline_svg(svg, f.id), number, escape(f.caption),
        files);
  }

  std::string html;
  html.reserve(1 << 20);
  html += "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n";
  html += "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n";
  html += "<title>" + escape(heading) + "</title>\n<style>" + std::string(kStyle) + "</style>\n";
  html += "</head>\n<body>\n<h1>" + escape(heading) + "</h1>\n";
  html += "<p class=\"lead\">" +
          escape(provenance.known ? fmt::format("Made by larmor {}; when, with which command "
                                                "line and seeds: provenance.json beside this page.",
                                                provenance.larmor_version)
                                  : std::string("Made outside a pipeline run.")) +
          fmt::format(" {} figures, {} left out or incomplete (listed below).", number,
                      missing.size()) +
          "</p>\n";
  html +=
      "<nav><ul><li><a href=\"#summary\">Summary</a></li><li><a href=\"#comparison\">The two "
      "instruments</a></li><li><a href=\"#sheets\">Current sheets</a></li>" +
      std::string(camera_scores.get() ? "<li><a href=\"#camera\">Star camera</a></li>" : "") +
      "<li><a href=\"#figures\">Figures</a></li><li><a href=\"#left-out\">Left out</a></li><li><a "
      "href=\"#provenance\">Provenance</a></li></ul></nav>\n";
  html +=
      "<p>Numbers are printed to the digits their sigma supports: the sigma to two "
      "significant digits, every number of its row to the same decimal place (below 1e-3 "
      "or from 1e6 on, with a common power of ten); a number without a sigma has six "
      "significant digits.</p>\n";

  html += "<section id=\"summary\">\n<h2>Summary</h2>\n";
  if (const auto* table = summary.get(); table != nullptr && table->rows() > 0)
    html += html_table(*table, summary_precision(*table));
  else
    html += "<p>No summary table (input summary).</p>\n";
  html += "</section>\n<section id=\"comparison\">\n<h2>The two instruments</h2>\n";
  if (const auto* table = comparison.get(); table != nullptr && table->rows() > 0)
    html += html_table(*table, comparison_precision(*table));
  else
    html +=
        "<p>No comparison of the two instruments (input comparison, or no quantity both "
        "report).</p>\n";
  html += "</section>\n<section id=\"sheets\">\n<h2>Current sheets</h2>\n";
  if (sheets.size() == 0) html += "<p>No sheets (input sheets).</p>\n";
  for (std::size_t k = 0; k < sheets.size(); ++k) {
    html += "<h3>" + escape(sheets.source(k)) + "</h3>\n";
    html += sheets[k].rows() > 0 ? html_table(sheets[k], sheets_precision(sheets[k]))
                                 : "<p>No sheet found.</p>\n";
  }
  if (const auto* truth = truth_sheets.get(); truth != nullptr && truth->rows() > 0)
    html += "<h3>Truth (simulator)</h3>\n" + html_table(*truth, plain_precision());
  if (const auto* scores = camera_scores.get())
    html += "</section>\n<section id=\"camera\">\n<h2>Star camera</h2>\n" +
            (scores->rows() > 0 ? camera_table_html(*scores)
                                : std::string("<p>No camera frame with truth.</p>\n"));
  html +=
      "</section>\n<section id=\"figures\">\n<h2>Figures</h2>\n" + figures_html + "</section>\n";
  html += "<section id=\"left-out\">\n<h2>Left out</h2>\n";
  if (missing.empty()) {
    html += "<p>Nothing: every figure is complete.</p>\n";
  } else {
    html += "<ul class=\"left-out\">\n";
    for (const auto& line : missing) html += "<li>" + escape(line) + "</li>\n";
    html += "</ul>\n";
  }
  html += "</section>\n<section id=\"provenance\">\n<h2>Provenance</h2>\n" +
          provenance_html(provenance) + "</section>\n</body>\n</html>\n";
  document->text = std::move(html);

  for (const auto& line : missing) context.info("left out: {}", line);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - begin).count();
  context.info("{} figures ({} files), {} left out or incomplete, page {:.0f} kB, {:.2f} s", number,
               document->files().size(), missing.size(),
               static_cast<double>(document->text.size()) / 1024.0, seconds);
  page.put(std::move(document));
}

}  // namespace larmor::report

LARMOR_STAGE(larmor::report::HtmlReport,
             "report.html",
             "The reduction report: one self-contained HTML page with tables, provenance and "
             "figures (PLplot), each figure also as SVG and PDF");
