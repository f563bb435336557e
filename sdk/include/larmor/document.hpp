#pragma once
// A document product: one text document (e.g. an HTML page) and the named files that go with
// it (e.g. its figures as SVG and PDF for a paper). The host writes it like every product, each
// file to a temporary name and renamed, and lists every file in provenance.json. A document is
// a stage's deliverable, so its files are named after the stage, not the output:
//
//   stage `report`, document extension "html"  ->  report.html
//   file "theta.svg"                          ->  report.theta.svg
//
// Two products of a run that would write the same file name fail the run before anything is
// written.

#include <iosfwd>
#include <string>
#include <string_view>
#include <vector>

#include "larmor/product.hpp"

namespace larmor {

class Document : public Product {
 public:
  using Base = Product;
  static constexpr std::string_view kind = "Document";

  // A file written beside the document.
  struct File {
    std::string name;  // e.g. "theta.svg": letters, digits, '_', '-', '.'; no path
    std::string content;
  };

  Document() = default;
  explicit Document(std::string extension);

  [[nodiscard]] std::string_view product_kind() const override { return kind; }
  void write(std::ostream& out) const override;  // the document's text
  [[nodiscard]] std::string_view file_extension() const override { return extension_; }

  // Adds a file; throws std::logic_error for a name that is empty, has a character outside
  // [A-Za-z0-9_.-], starts with '.', or was added before.
  void add_file(std::string name, std::string content);
  [[nodiscard]] const std::vector<File>& files() const { return files_; }

  std::string text;  // the document itself

 private:
  std::string extension_ = "html";
  std::vector<File> files_;
};

}  // namespace larmor
