// sdk/README.md, "A document: a page and its files": a Document output is written by the host
// as STAGE.EXT with each added file beside it as STAGE.NAME, and listed in provenance.json;
// run_provenance() gives the run's provenance so far (known is false outside a run).

#include "examples.hpp"
#include "larmor/document.hpp"

namespace examples {

// [example]
class FieldPage final : public larmor::Stage {
 public:
  larmor::Input<larmor::PerSpinField> per_spin{this, "per_spin", "the per-spin field"};
  larmor::Output<larmor::Document> page{this, "page", "a page, written as STAGE.html"};
  void run(larmor::StageContext& context) override {
    const auto provenance = context.run_provenance();
    auto document = std::make_shared<larmor::Document>("html");
    document->text = "<!DOCTYPE html><title>Bg</title><p>" + std::to_string(per_spin.get().rows()) +
                     " spins, pipeline " +
                     (provenance.known ? provenance.pipeline_name : "(none)") + "</p>";
    document->add_file("Bg.csv", "t_s,Bg_nT\n");  // written as STAGE.Bg.csv
    page.put(std::move(document));
  }
};
// [example]

}  // namespace examples

LARMOR_STAGE(examples::FieldPage, "example.field_page", "A page about the per-spin field");
