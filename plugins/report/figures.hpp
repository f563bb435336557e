#pragma once
// The report's figures as data, drawn by PLplot (Debian's libplplot, C++ binding plplotcxx):
// a figure is one or more panels stacked on a shared x axis (time, phase, magnitude), each
// with its named y axis and its series. One figure renders to SVG (PLplot's own `svg` driver, whose
// text stays text, so a page can be searched for its axis labels) or to PDF (`pdfcairo`, for a
// paper).

#include <string>
#include <vector>

namespace larmor::report {

enum class Mark { line, points };

struct Series {
  std::string label;  // in the legend; empty: no legend entry
  std::vector<double> x, y;
  Mark mark = Mark::line;
  int colour = 0;  // index into the figure palette (0 black, 1 blue, 2 orange, 3 green, ...)
  bool dashed = false;
};

struct Panel {
  std::string y_label;  // a name with its unit, e.g. "θ (deg)"
  std::vector<Series> series;
};

struct Figure {
  std::string id;       // file stem and HTML id: letters, digits, '_'
  std::string title;    // above the top panel
  std::string caption;  // under it on the page
  std::string x_label;  // shared by the panels, e.g. "flight time t (s)"
  std::vector<Panel> panels;

  // Every axis label: the x axis's, then each panel's y axis's.
  [[nodiscard]] std::vector<std::string> axis_labels() const;
};

enum class Format { svg, pdf };

// The figure as a file's bytes. Non-finite points are left out (a line breaks there). Throws
// std::runtime_error when PLplot cannot draw (a driver missing).
std::string render(const Figure& figure, Format format);

// The PLplot library's version, for provenance.
std::string plplot_version();

// PLplot's SVG with runs of plain <polyline>s of one style merged into one <path> each (the
// same drawing, a tenth of the bytes for a scatter plot). render() applies it.
std::string compact_svg(const std::string& svg);

// An SVG document as PLplot writes it, made fit to sit inside an HTML page: no XML prolog or
// DOCTYPE, and the size taken from the page (width 100 %, the viewBox keeps the shape).
std::string inline_svg(const std::string& svg, const std::string& figure_id);

}  // namespace larmor::report
