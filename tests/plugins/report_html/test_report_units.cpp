// The report's pieces on their own: the digits rule (digits.hpp), the figure module over PLplot
// (figures.hpp) and the Document product of the SDK core (larmor/document.hpp).

#include <gtest/gtest.h>

#include <cmath>
#include <regex>
#include <sstream>

#include "digits.hpp"
#include "figures.hpp"
#include "larmor/document.hpp"

using namespace larmor;
using namespace larmor::report;

namespace {

std::pair<std::string, std::string> measured(double value, double sigma) {
  const auto p = precision_of(sigma, value);
  return {format_number(value, p), format_number(sigma, p)};
}

}  // namespace

// Hand-worked cases of the one rule: sigma to two significant digits, value to its place.
TEST(ReportDigits, ValueToTheDecimalPlaceOfTwoDigitsOfSigma) {
  EXPECT_EQ(measured(1.23456, 0.0123), std::make_pair(std::string("1.235"), std::string("0.012")));
  EXPECT_EQ(measured(54321.234, 123.0), std::make_pair(std::string("54320"), std::string("120")));
  EXPECT_EQ(measured(20.0, 0.5), std::make_pair(std::string("20.00"), std::string("0.50")));
  EXPECT_EQ(measured(-3.14159, 1.0), std::make_pair(std::string("-3.1"), std::string("1.0")));
  EXPECT_EQ(measured(7.0, 15.0), std::make_pair(std::string("7"), std::string("15")));
}

TEST(ReportDigits, SigmaThatRoundsUpAPlaceMovesTheLastDigit) {
  // 0.0996 to two significant digits is 0.10, not 0.100.
  EXPECT_EQ(measured(2.71828, 0.0996), std::make_pair(std::string("2.72"), std::string("0.10")));
  EXPECT_EQ(measured(100.04, 9.96), std::make_pair(std::string("100"), std::string("10")));
}

TEST(ReportDigits, SmallAndLargeNumbersShareAPowerOfTen) {
  EXPECT_EQ(measured(-5.0e-6, 3.1e-7),
            std::make_pair(std::string("-5.00e-6"), std::string("0.31e-6")));
  EXPECT_EQ(measured(1.2345e7, 2.5e4),
            std::make_pair(std::string("1.2345e7"), std::string("0.0025e7")));
  // The truth printed beside a value takes the value's precision.
  const auto p = precision_of(3.1e-7, -5.0e-6);
  EXPECT_EQ(format_number(-4.0e-6, p), "-4.00e-6");
}

TEST(ReportDigits, NoNegativeZeroAndNoSigmaGivesSixDigits) {
  EXPECT_EQ(measured(-0.0004, 0.01).first, "0.000");
  EXPECT_EQ(format_number(3.14159265, precision_of(std::nan(""), 3.1)), "3.14159");
  EXPECT_EQ(format_number(3.14159265, precision_of(0.0, 3.1)), "3.14159");
  EXPECT_EQ(format_number(std::nan(""), precision_of(0.1, 1.0)), "");
  EXPECT_EQ(format_plain(123456789.0), "1.23457e+08");
}

// The rounded value is within half a last digit of the value, for many values and sigmas.
TEST(ReportDigits, RoundedValueIsWithinHalfALastDigit) {
  for (double sigma : {3e-9, 0.00042, 0.017, 0.25, 1.0, 4.9, 77.0, 1234.0}) {
    for (double value : {-12345.678, -0.5, 0.0123, 1.0, 3.3, 98765.4321}) {
      const auto p = precision_of(sigma, value);
      const std::string text = format_number(value, p);
      const double back = std::stod(text);  // stod reads "1.23e-6" too
      EXPECT_LE(std::abs(back - value), 0.5 * std::pow(10.0, p.last_place) * (1 + 1e-9))
          << value << " +- " << sigma << " -> " << text;
    }
  }
}

TEST(ReportFigures, SvgKeepsAxisLabelsAsTextAndPdfIsAPdf) {
  Figure f{.id = "test",
           .title = "A test figure",
           .caption = "",
           .x_label = "flight time t (s)",
           .panels = {}};
  Series points{"per spin #1", {}, {}, Mark::points, 1, false};  // '#' is PLplot's escape
  for (int i = 0; i < 500; ++i) {
    points.x.push_back(i);
    points.y.push_back(std::sin(i / 20.0));
  }
  points.y[100] = std::nan("");  // left out, no crash
  f.panels.push_back({.y_label = "θ (deg)", .series = {points}});
  f.panels.push_back(
      {.y_label = "residual (deg)", .series = {{"", {0, 1}, {0, 1}, Mark::line, 2, true}}});
  EXPECT_EQ(f.axis_labels(),
            (std::vector<std::string>{"flight time t (s)", "θ (deg)", "residual (deg)"}));

  const std::string svg = render(f, Format::svg);
  ASSERT_NE(svg.find("<svg"), std::string::npos);
  // PLplot writes text as character references inside <tspan>: decode and look for the labels.
  std::string text;
  const std::regex tspan(R"(<tspan[^>]*>([^<]*)</tspan>)");
  for (auto it = std::sregex_iterator(svg.begin(), svg.end(), tspan); it != std::sregex_iterator();
       ++it)
    text += (*it)[1].str() + "\n";
  EXPECT_NE(text.find("&#x74;&#x20;&#x28;&#x73;&#x29;"),
            std::string::npos);                                   // "t (s)" in "flight time t (s)"
  EXPECT_NE(text.find("&#x3b8;"), std::string::npos);             // θ
  EXPECT_NE(text.find("&#x20;&#x23;&#x31;"), std::string::npos);  // " #1", drawn literally
  // 500 points as crosses, merged: a few <path>s, not a thousand <polyline>s.
  EXPECT_LT(std::count(svg.begin(), svg.end(), '<'), 200);

  const std::string pdf = render(f, Format::pdf);
  ASSERT_GT(pdf.size(), 1000u);
  EXPECT_EQ(pdf.substr(0, 5), "%PDF-");

  const std::string inlined = inline_svg(svg, "test");
  EXPECT_EQ(inlined.find("<?xml"), std::string::npos);
  EXPECT_EQ(inlined.rfind("<svg", 0), 0u);
  EXPECT_EQ(inlined.find("width=\"900pt\""), std::string::npos);
  EXPECT_NE(inlined.find("viewBox"), std::string::npos);
}

// A line breaks at a NaN and across a gap of more than five median steps (a dropout), so it
// never draws data that is not there.
TEST(ReportFigures, ALineBreaksAtNaNAndAtAGapInTime) {
  Series line{"", {}, {}, Mark::line, 1, false};  // palette colour 1: #0072B2
  for (int i = 0; i < 100; ++i) {
    line.x.push_back(i < 50 ? i : i + 20);  // a 21 s step after 49 s, the others 1 s
    line.y.push_back(i == 80 ? std::nan("") : std::sin(i / 10.0));
  }
  Figure f{.id = "gap", .title = "", .caption = "", .x_label = "t (s)", .panels = {}};
  f.panels.push_back({.y_label = "y", .series = {line}});
  const std::string svg = render(f, Format::svg);
  const auto at = svg.find("stroke=\"#0072B2\"");
  ASSERT_NE(at, std::string::npos);
  const auto d = svg.find("d=\"", at);
  const std::string path = svg.substr(d, svg.find('"', d + 3) - d);
  // Three runs: x 0-49, 70-99 and 101-119 (the NaN at x = 100).
  EXPECT_EQ(std::count(path.begin(), path.end(), 'M'), 3) << path;
}

TEST(ReportFigures, CompactingMergesOnlyPlainPolylinesOfOneStyle) {
  const std::string svg =
      "<svg>\n<polyline stroke-width=\"1\" stroke=\"#000000\" stroke-opacity=\"1\" fill=\"none\" "
      "points=\"1,2 3,4\"/>\n<polyline stroke-width=\"1\" stroke=\"#000000\" stroke-opacity=\"1\" "
      "fill=\"none\" points=\"5,6 7,8 9,10\"/>\n<polyline stroke-width=\"1\" stroke=\"#FF0000\" "
      "stroke-opacity=\"1\" fill=\"none\" points=\"0,0 1,1\"/>\n<text>x</text></svg>";
  const std::string out = compact_svg(svg);
  EXPECT_NE(out.find("d=\"M1,2L3,4M5,6L7,8 9,10\""), std::string::npos) << out;
  EXPECT_NE(out.find("stroke=\"#FF0000\" stroke-opacity=\"1\" fill=\"none\" d=\"M0,0L1,1\""),
            std::string::npos)
      << out;
  EXPECT_NE(out.find("<text>x</text></svg>"), std::string::npos);
  EXPECT_EQ(out.find("<polyline"), std::string::npos);
}

TEST(ReportDocument, FilesArePlainNamesAddedOnce) {
  Document d("html");
  d.text = "<p>page</p>";
  d.add_file("theta.svg", "<svg/>");
  EXPECT_THROW(d.add_file("theta.svg", "again"), std::logic_error);
  EXPECT_THROW(d.add_file("../escape.svg", ""), std::logic_error);
  EXPECT_THROW(d.add_file("sub/dir.svg", ""), std::logic_error);
  EXPECT_THROW(d.add_file(".hidden", ""), std::logic_error);
  EXPECT_THROW(d.add_file("", ""), std::logic_error);
  EXPECT_THROW(Document("h/tml"), std::logic_error);
  ASSERT_EQ(d.files().size(), 1u);
  EXPECT_EQ(d.file_extension(), "html");
  std::ostringstream out;
  d.write(out);
  EXPECT_EQ(out.str(), "<p>page</p>");
}
