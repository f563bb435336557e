#include "figures.hpp"

#include <fmt/format.h>
#include <plstream.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <memory>
#include <mutex>
#include <regex>
#include <stdexcept>

namespace larmor::report {

std::vector<std::string> Figure::axis_labels() const {
  std::vector<std::string> labels{x_label};
  for (const auto& panel : panels) labels.push_back(panel.y_label);
  return labels;
}

namespace {

// cmap0: 0 the background, 1 black (axes, text), then the series colours (colour-blind safe
// Okabe-Ito order) addressed by Series::colour + 1.
constexpr PLINT palette_red[] = {255, 0, 0, 230, 0, 213, 204, 86, 120};
constexpr PLINT palette_green[] = {255, 0, 114, 159, 158, 94, 121, 180, 120};
constexpr PLINT palette_blue[] = {255, 0, 178, 0, 115, 0, 167, 233, 120};
constexpr PLINT palette_size = 9;

PLINT colour_index(int colour) {
  return 1 + std::clamp(colour, 0, palette_size - 2);
}

struct Range {
  double low = std::numeric_limits<double>::infinity();
  double high = -std::numeric_limits<double>::infinity();
  void add(double v) {
    if (!std::isfinite(v)) return;
    low = std::min(low, v);
    high = std::max(high, v);
  }
  // With a margin; a flat or empty range becomes a small one around its value.
  [[nodiscard]] Range padded() const {
    if (!(low <= high)) return {0.0, 1.0};
    if (high == low) {
      const double half = low == 0 ? 1.0 : std::abs(low) * 0.01;
      return {low - half, high + half};
    }
    const double margin = 0.04 * (high - low);
    return {low - margin, high + margin};
  }
};

// A step in x that counts as a gap in the data (a telemetry dropout): more than five times the
// series' median step; none for a series without a typical step (steps, a few vertices).
double gap_step(const Series& s) {
  const std::size_t n = std::min(s.x.size(), s.y.size());
  std::vector<double> steps;
  for (std::size_t i = 1; i < n; ++i)
    if (std::isfinite(s.x[i]) && std::isfinite(s.x[i - 1])) steps.push_back(s.x[i] - s.x[i - 1]);
  if (steps.size() < 10) return std::numeric_limits<double>::infinity();
  std::nth_element(steps.begin(), steps.begin() + static_cast<std::ptrdiff_t>(steps.size() / 2),
                   steps.end());
  const double median = steps[steps.size() / 2];
  return median > 0 ? 5.0 * median : std::numeric_limits<double>::infinity();
}

// The runs of consecutive finite points, so a line breaks at a NaN and across a gap.
template <class Draw>
void for_each_finite_run(const Series& s, Draw draw) {
  std::vector<PLFLT> x, y;
  const auto flush = [&] {
    if (!x.empty()) draw(x, y);
    x.clear();
    y.clear();
  };
  const double gap = s.mark == Mark::line ? gap_step(s) : std::numeric_limits<double>::infinity();
  const std::size_t n = std::min(s.x.size(), s.y.size());
  for (std::size_t i = 0; i < n; ++i) {
    if (std::isfinite(s.x[i]) && std::isfinite(s.y[i])) {
      if (!x.empty() && s.x[i] - x.back() > gap) flush();
      x.push_back(s.x[i]);
      y.push_back(s.y[i]);
    } else {
      flush();
    }
  }
  flush();
}

// How many characters the longest y tick label of PLplot's takes: its major-tick step is
// 1, 2 or 5 times a power of ten, the labels carry that step's decimals.
std::size_t tick_label_chars(const Range& y) {
  const double span = y.high - y.low;
  if (!(span > 0)) return 4;
  const double step = std::pow(10.0, std::floor(std::log10(span / 3.0)));
  const int decimals = std::max(0, -static_cast<int>(std::floor(std::log10(step))));
  std::size_t longest = 1;
  for (double v : {y.low, y.high})
    longest = std::max(longest, fmt::format("{:.{}f}", v, decimals).size());
  return longest;
}

// Text as PLplot draws it literally: '#' starts PLplot's escape sequences, "##" is a '#'.
std::string literal(std::string_view text) {
  std::string out;
  for (char c : text) {
    out += c;
    if (c == '#') out += '#';
  }
  return out;
}

// The corner of the panel where the fewest points lie, for the legend.
PLINT emptiest_corner(const Panel& panel, const Range& x, const Range& y) {
  const PLINT corners[] = {PL_POSITION_RIGHT | PL_POSITION_TOP, PL_POSITION_LEFT | PL_POSITION_TOP,
                           PL_POSITION_RIGHT | PL_POSITION_BOTTOM,
                           PL_POSITION_LEFT | PL_POSITION_BOTTOM};
  std::size_t counts[4] = {0, 0, 0, 0};
  for (const auto& s : panel.series) {
    // A line between sparse vertices passes through too: sample it densely.
    const std::size_t n = std::min(s.x.size(), s.y.size());
    for (std::size_t i = 0; i < n; ++i) {
      const int steps = s.mark == Mark::line && i + 1 < n ? 8 : 1;
      for (int k = 0; k < steps; ++k) {
        const double f = static_cast<double>(k) / steps;
        const double px = k == 0 ? s.x[i] : s.x[i] + f * (s.x[i + 1] - s.x[i]);
        const double py = k == 0 ? s.y[i] : s.y[i] + f * (s.y[i + 1] - s.y[i]);
        if (!std::isfinite(px) || !std::isfinite(py)) continue;
        const double u = (px - x.low) / (x.high - x.low), v = (py - y.low) / (y.high - y.low);
        const bool right = u > 0.6, left = u<0.4, top = v> 0.7, bottom = v < 0.3;
        counts[0] += right && top;
        counts[1] += left && top;
        counts[2] += right && bottom;
        counts[3] += left && bottom;
      }
    }
  }
  const auto best = std::min_element(std::begin(counts), std::end(counts)) - std::begin(counts);
  return corners[best];
}

void draw_legend(plstream& pls, const Panel& panel, const Range& x, const Range& y) {
  std::vector<const Series*> shown;
  for (const auto& s : panel.series)
    if (!s.label.empty()) shown.push_back(&s);
  if (shown.empty()) return;
  const auto n = static_cast<PLINT>(shown.size());
  std::vector<PLINT> options, colours, styles, symbol_numbers, box_colours, box_patterns;
  std::vector<PLFLT> widths, symbol_scales, box_scales, box_widths;
  std::vector<const char*> texts, symbols;
  std::vector<std::string> labels;
  labels.reserve(shown.size());
  for (const auto* s : shown) labels.push_back(literal(s->label));
  for (const auto* s : shown) {
    options.push_back(s->mark == Mark::line ? PL_LEGEND_LINE : PL_LEGEND_SYMBOL);
    colours.push_back(colour_index(s->colour));
    styles.push_back(s->dashed ? 2 : 1);
    widths.push_back(1.5);
    symbol_numbers.push_back(3);
    symbol_scales.push_back(0.8);
    symbols.push_back("•");
    texts.push_back(labels[texts.size()].c_str());
    box_colours.push_back(0);
    box_patterns.push_back(0);
    box_scales.push_back(0);
    box_widths.push_back(0);
  }
  std::vector<PLINT> text_colours(shown.size(), 1);
  PLFLT width = 0, height = 0;
  pls.legend(&width, &height, PL_LEGEND_BACKGROUND | PL_LEGEND_BOUNDING_BOX,
             emptiest_corner(panel, x, y) | PL_POSITION_INSIDE, 0.01, 0.02, 0.06, 0, 1, 1, 0, 0, n,
             options.data(), 0.8, 0.9, 1.6, 0.0, text_colours.data(), texts.data(),
             box_colours.data(), box_patterns.data(), box_scales.data(), box_widths.data(),
             colours.data(), styles.data(), widths.data(), colours.data(), symbol_scales.data(),
             symbol_numbers.data(), symbols.data());
}

// Whether PLplot has the device: plinit would otherwise ask on the terminal for another one.
bool has_device(std::string_view name) {
  // The caller provides the arrays; the count goes in as their size and comes out as used.
  std::vector<const char*> menu(128), names(128);
  const char** menu_data = menu.data();
  const char** names_data = names.data();
  int count = static_cast<int>(names.size());
  plgDevs(&menu_data, &names_data, &count);
  for (int i = 0; i < count; ++i)
    if (names[static_cast<std::size_t>(i)] != nullptr && name == names[static_cast<std::size_t>(i)])
      return true;
  return false;
}

// Cairo stamps a PDF with the time it was made (/CreationDate, /ModDate): a product must not
// depend on the wall clock, so each date's digits become 1970-01-01 00:00:00 in place (the
// same length, so the cross-reference offsets stay right).
void fix_pdf_dates(std::string& pdf) {
  constexpr std::string_view fixed = "19700101000000";
  for (const std::string_view key : {"/CreationDate (D:", "/ModDate (D:"}) {
    for (auto at = pdf.find(key); at != std::string::npos; at = pdf.find(key, at)) {
      std::size_t digit = 0;
      for (at += key.size(); at < pdf.size() && pdf[at] != ')'; ++at)
        if (pdf[at] >= '0' && pdf[at] <= '9') pdf[at] = digit < fixed.size() ? fixed[digit++] : '0';
    }
  }
}

// PLplot keeps global state: one figure at a time.
std::mutex plplot_mutex;

}  // namespace

std::string render(const Figure& figure, Format format) {
  const std::lock_guard lock(plplot_mutex);
  const char* device = format == Format::svg ? "svg" : "pdfcairo";
  if (!has_device(device))
    throw std::runtime_error(
        fmt::format("figure {}: PLplot has no '{}' device (install {})", figure.id, device,
                    format == Format::svg ? "libplplot17" : "plplot-driver-cairo"));
  const std::size_t panels = std::max<std::size_t>(figure.panels.size(), 1);
  char* buffer = nullptr;
  std::size_t length = 0;
  FILE* memory = open_memstream(&buffer, &length);
  if (memory == nullptr) throw std::runtime_error("figure " + figure.id + ": no memory stream");
  {
    // plend (the destructor) flushes and closes the stream it was given.
    plstream pls;
    pls.sdev(device);
    pls.sfile(memory);
    const PLINT width = 900;
    const auto height = static_cast<PLINT>(170 + 190 * panels);
    pls.spage(0, 0, width, height, 0, 0);
    pls.scmap0(palette_red, palette_green, palette_blue, palette_size);
    pls.init();
    pls.adv(0);
    // Text height in mm, not relative to the page: the same size of text in every figure.
    pls.schr(4.2, 1.0);
    // Tick labels as plain numbers up to 7 digits, not PLplot's "(x10^4)" beside the axis.
    pls.sxax(7, 0);
    pls.syax(7, 0);

    Range x_range;
    for (const auto& panel : figure.panels)
      for (const auto& s : panel.series)
        for (double v : s.x) x_range.add(v);
    const Range x = x_range.padded();

    // Panels share the x axis: tick labels and the x name only under the bottom one.
    const double left = 0.13, right = 0.97;
    const double bottom = 64.0 / height, top = 1.0 - 45.0 / height, gap = 12.0 / height;
    const double panel_height =
        (top - bottom - gap * static_cast<double>(panels - 1)) / static_cast<double>(panels);
    for (std::size_t k = 0; k < figure.panels.size(); ++k) {
      const auto& panel = figure.panels[k];
      const bool last = k + 1 == figure.panels.size();
      const double panel_top = top - static_cast<double>(k) * (panel_height + gap);
      Range y_range;
      for (const auto& s : panel.series)
        for (std::size_t i = 0; i < std::min(s.x.size(), s.y.size()); ++i)
          if (std::isfinite(s.x[i])) y_range.add(s.y[i]);
      const Range y = y_range.padded();
      pls.vpor(left, right, panel_top - panel_height, panel_top);
      pls.wind(x.low, x.high, y.low, y.high);
      const double arm_px = 1.6;
      const double arm_x = arm_px * (x.high - x.low) / ((right - left) * width);
      const double arm_y = arm_px * (y.high - y.low) / (panel_height * height);
      pls.col0(1);
      pls.lsty(1);
      pls.width(1.0);
      pls.box(last ? "bcnst" : "bcst", 0, 0, "bcnstv", 0, 0);
      // The y axis's name clear of its tick labels, however long they are.
      pls.mtex("l", 1.4 + 0.85 * static_cast<double>(tick_label_chars(y)), 0.5, 0.5,
               literal(panel.y_label).c_str());
      if (last) pls.mtex("b", 2.8, 0.5, 0.5, literal(figure.x_label).c_str());
      if (k == 0) pls.mtex("t", 1.2, 0.5, 0.5, literal(figure.title).c_str());
      for (const auto& s : panel.series) {
        pls.col0(colour_index(s.colour));
        pls.lsty(s.dashed ? 2 : 1);
        pls.width(1.5);
        for_each_finite_run(s, [&](std::vector<PLFLT>& px, std::vector<PLFLT>& py) {
          const auto n = static_cast<PLINT>(px.size());
          if (s.mark == Mark::line && n > 1) {
            pls.line(n, px.data(), py.data());
            return;
          }
          // A point is a small cross of lines, not a PLplot symbol: the SVG driver draws
          // symbols as text, one element each, and the page would be megabytes of glyphs.
          for (PLINT i = 0; i < n; ++i) {
            pls.join(px[i] - arm_x, py[i], px[i] + arm_x, py[i]);
            pls.join(px[i], py[i] - arm_y, px[i], py[i] + arm_y);
          }
        });
      }
      pls.lsty(1);
      pls.width(1.0);
      draw_legend(pls, panel, x, y);
    }
  }
  std::string bytes(buffer, length);
  std::free(buffer);
  if (format == Format::svg) bytes = compact_svg(bytes);
  if (format == Format::pdf) fix_pdf_dates(bytes);
  if (bytes.empty())
    throw std::runtime_error("figure " + figure.id + ": PLplot wrote nothing (driver missing?)");
  return bytes;
}

std::string plplot_version() {
  char version[80] = {};
  plgver(version);
  return version;
}

std::string compact_svg(const std::string& svg) {
  // PLplot's svg driver writes every line as its own <polyline> with four attributes; runs of
  // them with the same attributes become one <path>, which is what keeps scatter plots small.
  std::string out;
  out.reserve(svg.size() / 2);
  std::string style, path;
  const auto flush = [&] {
    if (path.empty()) return;
    out += "<path " + style + " fill=\"none\" d=\"" + path + "\"/>\n";
    path.clear();
  };
  const auto attribute = [](std::string_view element, std::string_view name) -> std::string {
    const auto key = std::string(name) + "=\"";
    const auto at = element.find(key);
    if (at == std::string_view::npos) return {};
    const auto begin = at + key.size();
    return std::string(element.substr(begin, element.find('"', begin) - begin));
  };
  std::size_t pos = 0;
  while (pos < svg.size()) {
    const auto start = svg.find("<polyline", pos);
    if (start == std::string::npos) break;
    const auto end = svg.find("/>", start);
    if (end == std::string::npos) break;
    const std::string_view element(svg.data() + start, end + 2 - start);
    const std::string_view between(svg.data() + pos, start - pos);
    const bool only_space = between.find_first_not_of(" \n\t") == std::string_view::npos;
    const bool plain =
        element.find("dasharray") == std::string_view::npos && attribute(element, "fill") == "none";
    if (!only_space || !plain) {
      flush();
      out.append(between);
    }
    if (!plain) {
      out.append(element);
      pos = end + 2;
      continue;
    }
    const auto this_style = "stroke-width=\"" + attribute(element, "stroke-width") +
                            "\" stroke=\"" + attribute(element, "stroke") + "\" stroke-opacity=\"" +
                            attribute(element, "stroke-opacity") + "\"";
    if (this_style != style) flush();
    style = this_style;
    const auto points = attribute(element, "points");
    const auto first_space = points.find(' ');
    path += "M" + points.substr(0, first_space);
    if (first_space != std::string::npos) path += "L" + points.substr(first_space + 1);
    pos = end + 2;
  }
  flush();
  out.append(svg, pos, std::string::npos);
  return out;
}

std::string inline_svg(const std::string& svg, const std::string& figure_id) {
  auto begin = svg.find("<svg");
  if (begin == std::string::npos) throw std::runtime_error("figure " + figure_id + ": not an SVG");
  std::string body = svg.substr(begin);
  // The page sets the size; the viewBox keeps the aspect.
  body = std::regex_replace(body, std::regex(R"(\s+width="[0-9.]+pt")"), "",
                            std::regex_constants::format_first_only);
  body = std::regex_replace(body, std::regex(R"(\s+height="[0-9.]+pt")"), "",
                            std::regex_constants::format_first_only);
  // PLplot names its clip paths the same in every file ("text-clipping0"): on one page the first
  // definition would clip every figure's text. Each figure's ids get its own prefix.
  body = std::regex_replace(body, std::regex(R"re(id="([^"]+)")re"), "id=\"" + figure_id + "-$1\"");
  body =
      std::regex_replace(body, std::regex(R"re(url\(#([^)]+)\))re"), "url(#" + figure_id + "-$1)");
  body = std::regex_replace(body, std::regex(R"re(href="#([^"]+)")re"),
                            "href=\"#" + figure_id + "-$1\"");
  body.replace(0, 4,
               "<svg role=\"img\" class=\"plot\" aria-labelledby=\"" + figure_id + "-title\"");
  return body;
}

}  // namespace larmor::report
