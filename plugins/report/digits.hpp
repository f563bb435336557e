#pragma once
// How the report prints a number: to the digits its sigma supports. One rule:
//
//   the sigma is rounded to two significant digits, and the value (and every number printed
//   with it: truth, difference, reference) to the same decimal place;
//   where the largest of them is below 1e-3 or at least 1e6 in size, all are written with the
//   same power of ten (5.00e-6 and 0.30e-6), so they line up;
//   a number without a usable sigma (none, zero, not finite) gets six significant digits;
//   a missing number (NaN) is an empty string.
//
// E.g. 54321.234 +- 123 -> "54320" +- "120"; 1.23456 +- 0.0123 -> "1.235" +- "0.012";
// -5.0e-6 +- 3.1e-7 -> "-5.00e-6" +- "0.31e-6".

#include <string>

namespace larmor::report {

struct Precision {
  bool from_sigma = false;  // false: six significant digits
  int last_place = 0;       // decimal exponent of the last digit printed
  int power = 0;            // common power of ten (0: plain notation)
};

// The precision a sigma gives to numbers up to `magnitude` in size.
Precision precision_of(double sigma, double magnitude);

std::string format_number(double value, const Precision& precision);

// Six significant digits (no sigma), empty for NaN.
std::string format_plain(double value);

}  // namespace larmor::report
