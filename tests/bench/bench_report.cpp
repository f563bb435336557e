// The report's figures (plugins/report/figures.hpp): one figure of the 1978 flight's size
// (1112 spins, two panels, points and a line) as SVG and as PDF, and the 5000-point scatter
// the star-sensor residuals are thinned to.

#include <benchmark/benchmark.h>

#include <cmath>

#include "figures.hpp"

namespace {

using namespace larmor::report;

Figure spins_figure(int points) {
  Series per_spin{"per spin", {}, {}, Mark::points, 1, false};
  Series fit{"fit", {}, {}, Mark::line, 2, false};
  Series residual{"", {}, {}, Mark::points, 0, false};
  for (int i = 0; i < points; ++i) {
    const double t = 70.0 + 0.4034 * i;
    per_spin.x.push_back(t);
    per_spin.y.push_back(44.5 - 0.008 * t + 0.22 * std::sin(t / 5.0) + 0.01 * std::sin(7.3 * i));
    fit.x.push_back(t);
    fit.y.push_back(44.5 - 0.008 * t + 0.22 * std::sin(t / 5.0));
    residual.x.push_back(t);
    residual.y.push_back(per_spin.y.back() - fit.y.back());
  }
  Figure f{
      .id = "bench", .title = "θ", .caption = "", .x_label = "flight time t (s)", .panels = {}};
  f.panels.push_back({.y_label = "θ (deg)", .series = {per_spin, fit}});
  f.panels.push_back({.y_label = "θ − fit (deg)", .series = {residual}});
  return f;
}

void BM_FigureSvg(benchmark::State& state) {
  const auto f = spins_figure(static_cast<int>(state.range(0)));
  for (auto _ : state) benchmark::DoNotOptimize(render(f, Format::svg));
}
BENCHMARK(BM_FigureSvg)->Arg(1112)->Arg(5000)->Unit(benchmark::kMillisecond);

void BM_FigurePdf(benchmark::State& state) {
  const auto f = spins_figure(static_cast<int>(state.range(0)));
  for (auto _ : state) benchmark::DoNotOptimize(render(f, Format::pdf));
}
BENCHMARK(BM_FigurePdf)->Arg(1112)->Arg(5000)->Unit(benchmark::kMillisecond);

}  // namespace
