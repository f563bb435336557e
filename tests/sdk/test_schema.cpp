// SDK core: table schemas, typed column keys, and the quantities table built on them.

#include <gtest/gtest.h>

#include <cmath>
#include <sstream>

#include "larmor/context.hpp"
#include "larmor/flight/flight.hpp"
#include "larmor/flight/quantities.hpp"
#include "larmor/schema.hpp"
#include "larmor/table.hpp"

namespace larmor {
namespace {

constexpr RealColumn time_s{"t_s", "s", "time"};
constexpr RealColumn field_nT{"B_nT", "nT", "field"};
constexpr IntegerColumn count{"count", "", "a count"};
constexpr TextColumn label{"label", "", "a label"};

const Schema& test_schema() {
  static const Schema schema{.name = "TestTable",
                             .doc = "for tests",
                             .columns = {time_s, field_nT, label.optional()},
                             .flags = {{1u << 0, "bad", "a bad row"}},
                             .pass_through = false};
  return schema;
}

TEST(Schema, TypedKeysReadWhatTheyWroteAndCheckTypeAndUnit) {
  Table table(test_schema());
  table.set(time_s, {1.0, 2.0}).set(field_nT, {50000.0, 50001.5});
  EXPECT_EQ(table[field_nT][1], 50001.5);
  EXPECT_EQ(table.value(time_s, 1), 2.0);
  EXPECT_FALSE(table.find(label).has_value());
  // The same name under another unit or type is not the same column.
  constexpr RealColumn field_in_tesla{"B_nT", "T", "wrong unit"};
  EXPECT_THROW((void)table[field_in_tesla], std::out_of_range);
  constexpr IntegerColumn time_as_integer{"t_s", "s", "wrong type"};
  EXPECT_THROW((void)table[time_as_integer], std::out_of_range);
  // One cell of a row that does not exist is a data error naming the column.
  try {
    (void)table.value(time_s, 5);
    FAIL() << "no error for row 6 of 2";
  } catch (const DataError& e) {
    EXPECT_NE(std::string(e.what()).find("'t_s'"), std::string::npos) << e.what();
  }
}

TEST(Schema, WritingAnUndeclaredColumnIsAnError) {
  Table table(test_schema());
  EXPECT_THROW(table.set(count, {1}), std::logic_error);
  constexpr RealColumn field_in_tesla{"B_nT", "T", "wrong unit"};
  EXPECT_THROW(table.set(field_in_tesla, {1.0}), std::logic_error);
  // A pass-through schema keeps any column.
  Table any;
  EXPECT_NO_THROW(any.set(count, {1}));
}

TEST(Schema, ProblemsOfATableNameEachDeparture) {
  Table good(test_schema());
  good.set(time_s, {1.0}).set(field_nT, {2.0});
  EXPECT_TRUE(test_schema().problems_of(good).empty());

  Table missing(test_schema());
  missing.set(time_s, {1.0});
  const auto missing_problems = test_schema().problems_of(missing);
  ASSERT_EQ(missing_problems.size(), 1u);
  EXPECT_NE(missing_problems[0].find("'B_nT'"), std::string::npos);

  Table extra(test_schema());
  extra.set(time_s, {1.0}).set(field_nT, {2.0});
  extra.add_column("stray_m", "m", std::vector<double>{3.0});
  extra.add_column("label", "deg", std::vector<std::string>{"x"});
  extra.set_flags({1u << 3});
  const auto extra_problems = test_schema().problems_of(extra);
  ASSERT_EQ(extra_problems.size(), 3u);
  EXPECT_NE(extra_problems[0].find("'stray_m' is not declared"), std::string::npos);
  EXPECT_NE(extra_problems[1].find("'label'"), std::string::npos);
  EXPECT_NE(extra_problems[2].find("0x8"), std::string::npos);
}

TEST(Schema, MismatchesBetweenWhatAnInputReadsAndAnOutputWrites) {
  // Needs a declared column: fits. Needs an optional one: does not fit (it may be absent).
  EXPECT_TRUE(schema_mismatches({time_s}, test_schema()).empty());
  EXPECT_TRUE(schema_mismatches({label.optional()}, test_schema()).empty());
  const auto optional_needed = schema_mismatches({label}, test_schema());
  ASSERT_EQ(optional_needed.size(), 1u);
  EXPECT_NE(optional_needed[0].find("optional"), std::string::npos);
  // Not declared at all, or declared with another unit.
  const auto absent = schema_mismatches({count}, test_schema());
  ASSERT_EQ(absent.size(), 1u);
  EXPECT_NE(absent[0].find("does not declare"), std::string::npos);
  EXPECT_TRUE(schema_mismatches({count.optional()}, test_schema()).empty());
  constexpr RealColumn field_in_tesla{"B_nT", "T", "wrong unit"};
  const auto unit = schema_mismatches({field_in_tesla}, test_schema());
  ASSERT_EQ(unit.size(), 1u);
  EXPECT_NE(unit[0].find("'T'"), std::string::npos);
}

TEST(Schema, TimedSpinCountsExtendTheRawKind) {
  const auto& raw = SpinCounts::kind_schema();
  const auto& timed = TimedSpinCounts::kind_schema();
  EXPECT_EQ(timed.columns.size(), raw.columns.size() + 2);
  EXPECT_NE(timed.find("t1_s"), nullptr);
  EXPECT_EQ(raw.find("t1_s"), nullptr);
  EXPECT_EQ(timed.flag("no_trajectory"), spin_flag::no_trajectory);
  EXPECT_THROW((void)raw.flag("no_trajectory"), std::logic_error);
  // Raw counts cannot satisfy an input that reads payload times.
  EXPECT_FALSE(schema_mismatches({TimedSpinCounts::t1_s}, raw).empty());
}

TEST(TableCsv, ARealCellWithoutValueIsAnEmptyField) {
  Table table(test_schema());
  table.set(time_s, {1.0, std::nan("")}).set(field_nT, {2.5, 3.0});
  std::ostringstream out;
  table.write(out);
  EXPECT_EQ(out.str(), "t_s,B_nT\n1,2.5\n,3\n");
}

TEST(Quantities, BuilderWritesOneRowPerQuantityWithItsStatus) {
  QuantitiesBuilder builder("magnetometer.test");
  builder.measured("omega_c", 44.3, 0.001, "deg/s")
      .upper_limit("rho_0", 0.01, "deg")
      .undetermined("CRA", "deg", 200.0);
  const auto table = builder.build();
  ASSERT_EQ(table->rows(), 3u);
  EXPECT_EQ((*table)[Quantities::status][1], quantity_status::upper_limit);
  EXPECT_EQ((*table)[Quantities::limit][1], 0.01);
  EXPECT_TRUE(std::isnan((*table)[Quantities::number][1]));
  EXPECT_EQ((*table)[Quantities::t_s][2], 200.0);
  EXPECT_TRUE(std::isnan((*table)[Quantities::t_s][0]));
  EXPECT_EQ((*table)[Quantities::source][0], "magnetometer.test");
  EXPECT_TRUE(Quantities::kind_schema().problems_of(*table).empty());
}

TEST(Quantities, ACanonicalQuantityInAnotherUnitIsRefused) {
  QuantitiesBuilder builder("test");
  EXPECT_THROW(builder.measured("omega_c", 0.77, 0.0, "rad/s"), std::logic_error);
  // A family's own quantity may use any unit.
  EXPECT_NO_THROW(builder.measured("my_own_quantity", 1.0, 0.0, "furlong"));
  // Every canonical name is listed once.
  const auto list = canonical_quantities();
  for (std::size_t i = 0; i < list.size(); ++i)
    for (std::size_t j = i + 1; j < list.size(); ++j) EXPECT_NE(list[i].name, list[j].name);
}

}  // namespace
}  // namespace larmor
