#pragma once
// The coefficient-file readers of the field-model stages, shared with fieldmodels.file, which
// picks one by the file's format. Each throws DataError with file:line for a malformed file.

#include <filesystem>
#include <memory>
#include <optional>

#include "larmor/geo/fieldmodel.hpp"

namespace larmor::fieldmodels {

// Validity of a single-epoch table, decimal years; unset: epoch .. epoch + 5.
struct ValidityYears {
  std::optional<double> from, to;
};

std::shared_ptr<FieldModel> read_iaga_table(const std::filesystem::path& file, bool strict);
std::shared_ptr<FieldModel> read_single_epoch_table(const std::filesystem::path& file,
                                                    ValidityYears validity,
                                                    bool strict);
std::shared_ptr<FieldModel> read_cof(const std::filesystem::path& file, bool strict);
std::shared_ptr<FieldModel> read_casacore_igrf(const std::filesystem::path& table, bool strict);

}  // namespace larmor::fieldmodels
