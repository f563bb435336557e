// report.html: the page says which figure it left out and why; and the main job's page, opened
// from its run folder by headless Chromium, has every figure with its axis labels, no network
// reference, the run's provenance, and a screenshot that is not blank.

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <regex>
#include <set>
#include <sstream>

#include "harness.hpp"
#include "larmor/document.hpp"
#include "larmor/flight/currents.hpp"
#include "larmor/flight/flight.hpp"
#include "pipeline.hpp"
#include "runner.hpp"

namespace fs = std::filesystem;
using namespace larmor;

namespace {

const fs::path kPipelines = fs::path(LARMOR_SOURCE_DIR) / "pipelines";

std::string read_file(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

std::size_t count_of(const std::string& text, const std::string& what) {
  std::size_t n = 0;
  for (auto at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}

// The figures of the page and the axis labels each must show: written here from the
// figure list of the issue, not read from the stage.
const std::map<std::string, std::vector<std::string>> kExpectedLabels = {
    {"theta", {"flight time t (s)", "θ (deg)", "θ − fit (deg)"}},
    {"theta_c", {"flight time t (s)", "θ_c (deg)"}},
    {"omega_s", {"flight time t (s)", "ω_s (deg/s)", "ω_s − fit (deg/s)"}},
    {"delta_phi_c", {"flight time t (s)", "Δφ_c (deg)", "Δφ_c − model (deg)"}},
    {"currents", {"flight time t (s)", "J (µA/m²)"}},
    {"star_residuals", {"flight time t (s)", "residual (µs)"}},
    {"field_models", {"flight time t (s)", "F (nT)", "ΔF (nT)", "ΔI (deg)", "ΔD (deg)"}},
    {"approximation_error", {"coning phase (deg)", "ΔBg (nT)", "Δθ (deg)"}},
    {"truth_errors", {"flight time t (s)", "Bg − truth (nT)", "θ − truth (deg)"}},
    {"star_completeness", {"V magnitude (mag)", "completeness (fraction)"}},
};

// The report stage with no inputs at all: no figure, and one line per figure saying why.
TEST(ReportHtml, WithoutInputsEveryFigureIsLeftOutWithItsReason) {
  harness::RecordingContext context;
  const auto outputs = harness::run_stage("report.html", {}, {}, context);
  const auto& page = harness::product<Document>(outputs, "page");
  EXPECT_TRUE(page.files().empty());
  EXPECT_EQ(count_of(page.text, "<figure"), 0u);
  for (const std::string line :
       {"θ(t) with the coning fit: no per-spin field (input per_spin)",
        "θ_c(t): no θ_c series (input theta_c)",
        "ω_s(t) and its residual: no spin phase (input spin_phase)",
        "Δφ_c from both instruments: no star spin phase", "J(t): no current sheets (input sheets)",
        "star-sensor residuals: no transits",
        "field models along the trajectory: no model (input models)",
        "approximation error against coning phase: no table",
        "errors against truth: no truth (input truth_spins",
        "star completeness per magnitude: no detection scores"}) {
    EXPECT_NE(page.text.find("<li>" + line), std::string::npos) << line;
    EXPECT_NE(context.text().find("left out: " + line), std::string::npos) << line;
  }
  EXPECT_NE(page.text.find("No run provenance"), std::string::npos);
  EXPECT_NE(page.text.find("0 figures, 10 left out"), std::string::npos);
}

// Only a per-spin field: theta(t) is drawn, the page says its fit is missing, and the figure's
// files go with the document (svg and pdf).
TEST(ReportHtml, APartialFigureSaysWhatItLacks) {
  auto per_spin = std::make_shared<PerSpinField>();
  std::vector<double> t, bg, theta;
  std::vector<std::int64_t> spin;
  for (int i = 0; i < 50; ++i) {
    spin.push_back(i);
    t.push_back(100 + i);
    bg.push_back(50000 + i);
    theta.push_back(20 + 0.1 * std::sin(i));
  }
  per_spin->set(PerSpinField::spin, spin);
  per_spin->set(PerSpinField::t_max_s, t);
  per_spin->set(PerSpinField::t_mid_s, t);
  per_spin->set(PerSpinField::period_s, std::vector<double>(50, 1.0));
  per_spin->set(PerSpinField::Bg_nT, bg);
  per_spin->set(PerSpinField::theta_deg, theta);
  per_spin->set(PerSpinField::branch, std::vector<std::string>(50, "plus"));
  per_spin->set_flags(std::vector<std::uint32_t>(50, 0));
  harness::RecordingContext context;
  const auto outputs = harness::run_stage("report.html", {}, {{"per_spin", per_spin}}, context);
  const auto& page = harness::product<Document>(outputs, "page");
  EXPECT_EQ(count_of(page.text, "<figure"), 1u);
  EXPECT_NE(page.text.find("id=\"fig-theta\""), std::string::npos);
  EXPECT_NE(page.text.find("<li>θ(t): the coning fit's line"), std::string::npos);
  EXPECT_NE(page.text.find("no coning residuals (input coning_residuals)"), std::string::npos);
  // The truth-errors figure needs truth too, and says so although per_spin is there.
  EXPECT_NE(page.text.find("errors against truth: no truth"), std::string::npos);
  ASSERT_EQ(page.files().size(), 2u);
  EXPECT_EQ(page.files()[0].name, "theta.svg");
  EXPECT_EQ(page.files()[1].name, "theta.pdf");
  EXPECT_EQ(page.files()[1].content.substr(0, 5), "%PDF-");
}

// Sheets from two sources beside the truth: J(t) is drawn, the flagged sheet is not, the
// source with none determined is named, and the table prints J to the digits of its sigma.
TEST(ReportHtml, SheetsAreDrawnAndTabulatedToTheirSigma) {
  const auto sheets_of = [](const std::string& source, std::vector<double> J,
                            std::vector<std::uint32_t> flags) {
    auto table = std::make_shared<Sheets>();
    const std::size_t n = J.size();
    table->set(Sheets::source, std::vector<std::string>(n, source));
    std::vector<double> enter, exit;
    for (std::size_t i = 0; i < n; ++i) {
      enter.push_back(95.0 + 75.0 * static_cast<double>(i));
      exit.push_back(170.0 + 50.0 * static_cast<double>(i));
    }
    table->set(Sheets::t_enter_s, enter);
    table->set(Sheets::sigma_t_enter_s, std::vector<double>(n, 0.43));
    table->set(Sheets::t_exit_s, exit);
    table->set(Sheets::sigma_t_exit_s, std::vector<double>(n, 0.43));
    table->set(Sheets::J_A_per_m2, J);
    table->set(Sheets::sigma_J_A_per_m2, std::vector<double>(n, 3.1e-7));
    table->set(Sheets::orientation_deg, std::vector<double>(n, std::nan("")));
    table->set(Sheets::sigma_orientation_deg, std::vector<double>(n, std::nan("")));
    std::vector<std::string> reasons;
    for (auto f : flags) reasons.push_back(f ? "beta near -I" : "");
    table->set(Sheets::reason, reasons);
    table->set_flags(flags);
    return table;
  };
  auto truth = std::make_shared<TruthSheets>();
  truth->set(TruthSheets::t_enter_s, std::vector<double>{95, 170});
  truth->set(TruthSheets::t_exit_s, std::vector<double>{170, 220});
  truth->set(TruthSheets::J_A_per_m2, std::vector<double>{-5e-6, 4e-6});
  truth->set(TruthSheets::orientation_deg, std::vector<double>{0, 0});
  truth->set(TruthSheets::thickness_m, std::vector<double>{5e4, 3e4});
  truth->set(TruthSheets::jump_nT, std::vector<double>{-334, 153});
  truth->set_flags({0, 0});
  harness::RecordingContext context;
  const auto outputs = harness::run_stage_with_lists(
      "report.html", {},
      {{"sheets",
        {sheets_of("star_sensor", {-5.04e-6, 4.1e-6}, {0, 0}),
         sheets_of("magnetometer", {-3.0e-6}, {sheet_flag::along_field})}},
       {"truth_sheets", {truth}}},
      context);
  const auto& page = harness::product<Document>(outputs, "page");
  EXPECT_EQ(count_of(page.text, "<figure"), 1u);
  EXPECT_NE(page.text.find("id=\"fig-currents\""), std::string::npos);
  EXPECT_NE(page.text.find("<td class=\"num\">-5.04e-6</td><td class=\"num\">0.31e-6</td>"),
            std::string::npos);
  EXPECT_NE(page.text.find("<td class=\"num\">95.00</td><td class=\"num\">0.43</td>"),
            std::string::npos);
  EXPECT_NE(page.text.find("<td>along_field</td>"), std::string::npos);
  EXPECT_NE(page.text.find("J(t): source magnetometer has no sheet with a determined J"),
            std::string::npos);
  // The legend names the truth beside star_sensor (magnetometer has nothing to draw).
  const std::string svg = page.files().at(0).content;
  EXPECT_NE(svg.find("&#x74;&#x72;&#x75;&#x74;&#x68;"), std::string::npos);  // "truth"
}

fs::path run_pipeline_into(const std::string& pipeline,
                           const std::vector<std::string>& overrides,
                           const std::string& name) {
  const auto run = harness::run_pipeline_file(kPipelines / pipeline, overrides, name, 2);
  EXPECT_TRUE(run.result.ok) << run.result.failed_stage << ": " << run.result.message;
  EXPECT_EQ(run.result.documents, std::vector<fs::path>{run.folder / "report.html"});
  return run.folder;
}

// Chromium's command: headless, no sandbox (tests may run as root), no network, no GPU.
int chromium(const std::string& arguments, const fs::path& output) {
  const std::string command = std::string(LARMOR_CHROMIUM) +
                              " --headless --no-sandbox --disable-gpu --no-first-run "
                              "--disable-extensions --user-data-dir=" +
                              (output.parent_path() / "chromium-profile").string() + " " +
                              arguments + " > " + output.string() + " 2> " +
                              (output.string() + ".stderr");
  return std::system(command.c_str());
}

// Each figure's text in the DOM Chromium built: every <tspan>'s content, decoded.
std::map<std::string, std::set<std::string>> figure_texts(const std::string& dom) {
  std::map<std::string, std::set<std::string>> texts;
  const std::regex figure(R"re(<figure id="fig-([a-z_]+)")re");
  const std::regex tspan(R"re(<tspan[^>]*>([^<]*)</tspan>)re");
  for (auto it = std::sregex_iterator(dom.begin(), dom.end(), figure); it != std::sregex_iterator();
       ++it) {
    const auto begin = static_cast<std::size_t>(it->position(0));
    const auto end = dom.find("</figure>", begin);
    const std::string body = dom.substr(begin, end - begin);
    auto& set = texts[(*it)[1].str()];
    for (auto t = std::sregex_iterator(body.begin(), body.end(), tspan);
         t != std::sregex_iterator(); ++t)
      set.insert((*t)[1].str());
  }
  return texts;
}

// The page and its figures are products of the run, listed in provenance.json, with the
// host's provenance on the page and nothing to fetch.
void check_page_in_run_folder(const fs::path& folder) {
  ASSERT_TRUE(fs::exists(folder / "report.html"));
  std::ifstream in(folder / "provenance.json");
  const auto provenance = nlohmann::json::parse(in);
  std::set<std::string> products;
  for (const auto& p : provenance["products"]) products.insert(p.get<std::string>());
  EXPECT_TRUE(products.count("report.html"));
  for (const auto& [id, labels] : kExpectedLabels) {
    EXPECT_TRUE(products.count("report." + id + ".svg")) << id;
    EXPECT_TRUE(products.count("report." + id + ".pdf")) << id;
    EXPECT_TRUE(fs::exists(folder / ("report." + id + ".svg"))) << id;
    EXPECT_EQ(read_file(folder / ("report." + id + ".pdf")).substr(0, 5), "%PDF-") << id;
  }
  // The page shows the provenance the host writes: the same pipeline hash, the input files.
  const std::string page = read_file(folder / "report.html");
  EXPECT_NE(page.find(provenance["pipeline"]["sha256"].get<std::string>()), std::string::npos);
  for (const auto& file : provenance["input_files"]) {
    EXPECT_NE(page.find(file["sha256"].get<std::string>()), std::string::npos) << file["path"];
  }
  EXPECT_GT(provenance["input_files"].size(), 0u);
  EXPECT_NE(page.find("<th>PLplot (the figures)</th><td>5."), std::string::npos);
  // Self-contained: nothing to fetch (the only URLs are SVG's XML namespaces).
  EXPECT_EQ(page.find("src="), std::string::npos);
  EXPECT_EQ(page.find("<link"), std::string::npos);
  EXPECT_EQ(page.find("<script"), std::string::npos);
  const std::regex url(R"(https?://[^"]*)");
  for (auto it = std::sregex_iterator(page.begin(), page.end(), url); it != std::sregex_iterator();
       ++it)
    EXPECT_TRUE((*it).str().starts_with("http://www.w3.org/")) << (*it).str();
}

// Chromium's DOM: every figure with its axis labels; the tables; what is missing, said.
void check_dom_in_chromium(const fs::path& folder) {
  const auto url = "file://" + fs::absolute(folder / "report.html").string();
  const auto dom_file = folder / "dom.html";
  ASSERT_EQ(chromium("--dump-dom " + url, dom_file), 0) << read_file(dom_file.string() + ".stderr");
  const std::string dom = read_file(dom_file);
  ASSERT_GT(dom.size(), 10000u);

  // The 1978 scenario has every input.
  EXPECT_EQ(count_of(dom, "<figure "), kExpectedLabels.size());
  const auto texts = figure_texts(dom);
  EXPECT_EQ(texts.size(), kExpectedLabels.size());
  for (const auto& [id, labels] : kExpectedLabels) {
    ASSERT_TRUE(texts.count(id)) << "no figure " << id;
    for (const auto& label : labels)
      EXPECT_TRUE(texts.at(id).count(label))
          << "figure " << id << " lacks the axis label '" << label << "'";
  }
  // Nothing is missing in the main job: no left-out line.
  EXPECT_EQ(dom.find("only the truth is drawn"), std::string::npos);
  EXPECT_EQ(dom.find("<ul class=\"left-out\">"), std::string::npos);
  // The tables are there with numbers.
  EXPECT_NE(dom.find("<section id=\"summary\">"), std::string::npos);
  EXPECT_NE(dom.find("<section id=\"comparison\">"), std::string::npos);
  EXPECT_NE(dom.find("omega_s"), std::string::npos);
}

// Chromium's screenshot: real pixel variance, in every band down the page.
void check_screenshot_in_chromium(const fs::path& folder) {
  const auto url = "file://" + fs::absolute(folder / "report.html").string();
  const auto png = folder / "screenshot.png";
  // A tall window: the summary, the comparison and the first figures.
  ASSERT_EQ(
      chromium("--hide-scrollbars --window-size=1280,4000 --screenshot=" + png.string() + " " + url,
               folder / "screenshot.log"),
      0);
  const cv::Mat image = cv::imread(png.string(), cv::IMREAD_GRAYSCALE);
  ASSERT_FALSE(image.empty()) << "no screenshot at " << png;
  EXPECT_EQ(image.cols, 1280);
  cv::Scalar mean, deviation;
  cv::meanStdDev(image, mean, deviation);
  // A blank page is one grey level; text, tables and plots spread them.
  EXPECT_GT(deviation[0], 20.0) << "mean " << mean[0];
  const double dark =
      static_cast<double>(cv::countNonZero(image < 128)) / static_cast<double>(image.total());
  EXPECT_GT(dark, 0.01);
  EXPECT_LT(dark, 0.5);
  // Every band of 500 rows down the page holds something (no figure blank at its place).
  for (int top = 0; top + 500 <= image.rows; top += 500) {
    cv::Scalar band_mean, band_deviation;
    cv::meanStdDev(image.rowRange(top, top + 500), band_mean, band_deviation);
    EXPECT_GT(band_deviation[0], 5.0) << "rows " << top << "-" << top + 500;
  }
}

// The main job with the report stage, run once (about 7 s), checked three ways.
TEST(MainJobReport, PageInTheRunFolderAndInHeadlessChromium) {
  const auto folder = run_pipeline_into("poker-flat-1978.yaml", {}, "report-main");
  {
    SCOPED_TRACE("the run folder");
    check_page_in_run_folder(folder);
  }
  if (std::string(LARMOR_CHROMIUM).empty() || !fs::exists(LARMOR_CHROMIUM))
    GTEST_SKIP() << "chromium is not installed (Debian package chromium): the page was checked "
                    "as a file only, not in a browser";
  {
    SCOPED_TRACE("Chromium's DOM");
    check_dom_in_chromium(folder);
  }
  {
    SCOPED_TRACE("Chromium's screenshot");
    check_screenshot_in_chromium(folder);
  }
}

}  // namespace

namespace {

// A flight folder without star data and without truth sheets (tests/data/example-flight): the
// page draws the magnetometer's figures (J(t) from its Delta phi_c alone) and says which it left
// out, in the browser too.
TEST(ReportHtml, AFlightWithoutStarDataSaysWhichFiguresAreMissing) {
  const auto folder = run_pipeline_into("reduce-flight.yaml",
                                        {"flight.path=" + std::string(LARMOR_EXAMPLE_FLIGHT_DIR)},
                                        "report-example");
  const std::string page = read_file(folder / "report.html");
  for (const std::string id : {"theta", "theta_c", "omega_s", "delta_phi_c", "currents",
                               "field_models", "approximation_error", "truth_errors"})
    EXPECT_NE(page.find("<figure id=\"fig-" + id + "\""), std::string::npos) << id;
  for (const std::string line :
       {"ω_s(t): the star sensor's spin rate is not drawn: no star attitude",
        "Δφ_c: the star sensor's curve is left out: no star spin phase",
        "J(t): no truth drawn: no true sheets (input truth_sheets)",
        "star-sensor residuals: no transits of a star attitude fit",
        "star completeness per magnitude: no detection scores"})
    EXPECT_NE(page.find("<li>" + line), std::string::npos) << line;
  EXPECT_FALSE(fs::exists(folder / "report.star_residuals.svg"));
  if (std::string(LARMOR_CHROMIUM).empty() || !fs::exists(LARMOR_CHROMIUM))
    GTEST_SKIP() << "chromium is not installed (Debian package chromium): the page was checked "
                    "as a file only";
  const auto dom_file = folder / "dom.html";
  ASSERT_EQ(
      chromium("--dump-dom file://" + fs::absolute(folder / "report.html").string(), dom_file), 0);
  const std::string dom = read_file(dom_file);
  EXPECT_EQ(count_of(dom, "<figure "), 8u);
  EXPECT_EQ(count_of(dom, "<li>"), 5u + 6u);  // the left-out lines and the contents
}

}  // namespace

namespace {

// theta all NaN (bad input upstream): no empty figure drawn without a word.
TEST(ReportHtml, AFigureWithoutAFiniteValueIsLeftOutWithItsReason) {
  auto per_spin = std::make_shared<PerSpinField>();
  const std::size_t n = 20;
  std::vector<double> t;
  std::vector<std::int64_t> spin;
  for (std::size_t i = 0; i < n; ++i) {
    spin.push_back(static_cast<std::int64_t>(i));
    t.push_back(100.0 + static_cast<double>(i));
  }
  per_spin->set(PerSpinField::spin, spin);
  per_spin->set(PerSpinField::t_max_s, t);
  per_spin->set(PerSpinField::t_mid_s, t);
  per_spin->set(PerSpinField::period_s, std::vector<double>(n, 1.0));
  per_spin->set(PerSpinField::Bg_nT, std::vector<double>(n, 5e4));
  per_spin->set(PerSpinField::theta_deg, std::vector<double>(n, std::nan("")));
  per_spin->set(PerSpinField::branch, std::vector<std::string>(n, "plus"));
  per_spin->set_flags(std::vector<std::uint32_t>(n, 0));
  harness::RecordingContext context;
  const auto outputs = harness::run_stage("report.html", {}, {{"per_spin", per_spin}}, context);
  const auto& page = harness::product<Document>(outputs, "page");
  EXPECT_EQ(count_of(page.text, "<figure"), 0u);
  EXPECT_NE(page.text.find("the panel 'θ (deg)' has no finite value to draw"), std::string::npos);
  EXPECT_TRUE(page.files().empty());
}

}  // namespace
