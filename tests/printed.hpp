#pragma once
// A value printed in docs/model.md with the digits it shows: the tolerance is half a unit of its last
// digit (and at least `relative` of it), so that "4.19e-4" accepts [4.185e-4, 4.195e-4].
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <string>

inline void expect_printed(double value, const char* printed, const std::string& what, double relative = 0.0) {
  const double expected = std::strtod(printed, nullptr);
  std::string mantissa(printed);
  int exponent = 0;
  if (const auto e = mantissa.find_first_of("eE"); e != std::string::npos) {
    exponent = std::atoi(mantissa.c_str() + e + 1);
    mantissa.resize(e);
  }
  const auto dot = mantissa.find('.');
  const int decimals = dot == std::string::npos ? 0 : static_cast<int>(mantissa.size() - dot - 1);
  const double tolerance = std::max(0.5 * std::pow(10.0, exponent - decimals), relative * std::abs(expected));
  EXPECT_NEAR(value, expected, tolerance) << what << ": docs/model.md prints " << printed;
}
