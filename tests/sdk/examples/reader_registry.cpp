// sdk/README.md, "A reader in a registry": file formats as data. Each format is one entry
// {name, sniff, read}; one generic stage picks the first reader whose sniff accepts the file,
// and a new format is one more entry in a file of its own. plugins/fieldmodels does this for
// coefficient files (fieldmodels.file and one stage per format).

#include <istream>
#include <sstream>

#include "examples.hpp"

namespace examples {

inline constexpr larmor::TextColumn key{"key", "", "left of the separator"};
inline constexpr larmor::TextColumn value{"value", "", "right of the separator"};
inline const larmor::Schema pairs_schema{.name = "pairs", .columns = {key, value}};

// [example]
struct Reader {
  std::string_view name;
  bool (*sniff)(std::string_view first_line);
  larmor::Table (*read)(std::istream& in);
};
std::vector<Reader>& readers() {
  static std::vector<Reader> list;
  return list;
}
struct RegisterReader {
  explicit RegisterReader(Reader reader) { readers().push_back(reader); }
};
// [example]

namespace {

larmor::Table read_pairs(std::istream& in, char separator) {
  std::vector<std::string> keys, values;
  for (std::string line; std::getline(in, line);) {
    const auto at = line.find(separator);
    if (at == std::string::npos) continue;
    keys.push_back(line.substr(0, at));
    values.push_back(line.substr(at + 1));
  }
  larmor::Table table(pairs_schema);
  table.set(key, std::move(keys)).set(value, std::move(values));
  return table;
}

// Two formats, each one entry (in a real plugin, each in a file of its own).
const RegisterReader equals_format{
    {"equals", [](std::string_view line) { return line.find('=') != std::string_view::npos; },
     [](std::istream& in) { return read_pairs(in, '='); }}};
const RegisterReader colon_format{
    {"colon", [](std::string_view line) { return line.find(':') != std::string_view::npos; },
     [](std::istream& in) { return read_pairs(in, ':'); }}};

}  // namespace

// The generic stage: the text of a file in any registered format (a parameter, to keep the
// example free of files).
class AnyPairs final : public larmor::Stage {
 public:
  larmor::Param<std::string> text{this, {.name = "text", .doc = "the file's content"}};
  larmor::Output<larmor::Table> pairs{this, "pairs", "key, value", pairs_schema};
  void run(larmor::StageContext& context) override {
    const std::string first_line = text().substr(0, text().find('\n'));
    for (const auto& reader : readers())
      if (reader.sniff(first_line)) {
        std::istringstream in(text());
        context.info("format {}", reader.name);
        pairs.put(std::make_shared<larmor::Table>(reader.read(in)));
        return;
      }
    throw larmor::DataError("no registered format recognises '" + first_line + "'");
  }
};

}  // namespace examples

LARMOR_STAGE(examples::AnyPairs, "example.any_pairs", "Key-value pairs in any registered format");
