// Table-driven bad-input tests: ValidateMeasurements, ValidateRangeCovariance,
// CheckRotationObservable, and SolveSdWls returning the same statuses (never
// aborting).
#include "rangepose/core/validation.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "rangepose/globalinit/sdwls_solver.h"
#include "rangepose/testing/instances.h"

namespace rangepose {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

using Measurements = std::vector<RangeMeasurement>;

Measurements ValidMeasurements(int n = 5) {
  testing::InstanceOptions opt;
  opt.num_measurements = n;
  opt.sigma = 0.05;
  return testing::GenerateInstance(opt, 17).measurements;
}

struct BadMeasurementCase {
  const char* name;
  std::function<void(Measurements*)> corrupt;
  StatusCode code;
  // Must appear in the message (names the field and index).
  const char* message_contains;
  // Whether the sigmas are involved (the full-covariance path ignores them).
  bool sigma_only = false;
};

std::vector<BadMeasurementCase> BadMeasurementCases() {
  return {
      {"empty", [](Measurements* m) { m->clear(); },
       StatusCode::kInvalidArgument, "need at least 3"},
      {"two", [](Measurements* m) { m->resize(2); },
       StatusCode::kInvalidArgument, "need at least 3"},
      {"u_x_nan", [](Measurements* m) { (*m)[2].u.x() = kNaN; },
       StatusCode::kInvalidArgument, "measurements[2].u"},
      {"u_y_inf", [](Measurements* m) { (*m)[0].u.y() = kInf; },
       StatusCode::kInvalidArgument, "measurements[0].u"},
      {"v_x_neg_inf", [](Measurements* m) { (*m)[4].v.x() = -kInf; },
       StatusCode::kInvalidArgument, "measurements[4].v"},
      {"v_y_nan", [](Measurements* m) { (*m)[1].v.y() = kNaN; },
       StatusCode::kInvalidArgument, "measurements[1].v"},
      {"range_nan", [](Measurements* m) { (*m)[3].range = kNaN; },
       StatusCode::kInvalidArgument, "measurements[3].range"},
      {"range_inf", [](Measurements* m) { (*m)[3].range = kInf; },
       StatusCode::kInvalidArgument, "measurements[3].range"},
      {"range_zero", [](Measurements* m) { (*m)[2].range = 0.0; },
       StatusCode::kInvalidArgument, "measurements[2].range"},
      {"range_negative", [](Measurements* m) { (*m)[0].range = -1.0; },
       StatusCode::kInvalidArgument, "measurements[0].range"},
      {"sigma_nan", [](Measurements* m) { (*m)[2].sigma = kNaN; },
       StatusCode::kInvalidArgument, "measurements[2].sigma", true},
      {"sigma_inf", [](Measurements* m) { (*m)[2].sigma = kInf; },
       StatusCode::kInvalidArgument, "measurements[2].sigma", true},
      {"sigma_zero", [](Measurements* m) { (*m)[2].sigma = 0.0; },
       StatusCode::kInvalidArgument, "measurements[2].sigma", true},
      {"sigma_negative", [](Measurements* m) { (*m)[4].sigma = -0.1; },
       StatusCode::kInvalidArgument, "measurements[4].sigma", true},
      {"all_u_coincide",
       [](Measurements* m) {
         for (RangeMeasurement& r : *m) r.u = Eigen::Vector2d(3.0, -1.0);
       },
       StatusCode::kUnobservable, "all u coincide"},
      {"all_v_coincide",
       [](Measurements* m) {
         for (RangeMeasurement& r : *m) r.v = Eigen::Vector2d(0.5, 2.0);
       },
       StatusCode::kUnobservable, "all v coincide"},
  };
}

// What ValidateMeasurements + CheckRotationObservable report together.
Status ValidateAll(const Measurements& ms, bool check_sigma) {
  Status s = ValidateMeasurements(ms, 3, check_sigma);
  if (!s.ok()) return s;
  return CheckRotationObservable(ms);
}

TEST(ValidationTest, ValidInputIsOk) {
  const Measurements ms = ValidMeasurements();
  EXPECT_TRUE(ValidateMeasurements(ms).ok());
  EXPECT_TRUE(CheckRotationObservable(ms).ok());
  EXPECT_TRUE(ValidateRangeCovariance(Eigen::MatrixXd::Identity(5, 5), 5).ok());
  // Three measurements are enough.
  EXPECT_TRUE(ValidateMeasurements(ValidMeasurements(3)).ok());
}

TEST(ValidationTest, BadMeasurements) {
  for (const BadMeasurementCase& c : BadMeasurementCases()) {
    SCOPED_TRACE(c.name);
    Measurements ms = ValidMeasurements();
    c.corrupt(&ms);
    const Status s = ValidateAll(ms, /*check_sigma=*/true);
    EXPECT_EQ(s.code(), c.code) << s.ToString();
    EXPECT_NE(s.message().find(c.message_contains), std::string::npos)
        << "message does not name \"" << c.message_contains
        << "\": " << s.message();
    // Without sigma checking, the sigma cases pass and the others do not.
    const Status s2 = ValidateAll(ms, /*check_sigma=*/false);
    if (c.sigma_only) {
      EXPECT_TRUE(s2.ok()) << s2.ToString();
    } else {
      EXPECT_EQ(s2.code(), c.code) << s2.ToString();
    }
  }
}

TEST(ValidationTest, MinMeasurementsParameter) {
  const Measurements ms = ValidMeasurements(4);
  EXPECT_TRUE(ValidateMeasurements(ms, 4).ok());
  const Status s = ValidateMeasurements(ms, 5);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("need at least 5"), std::string::npos)
      << s.message();
}

// Unobservability is judged relative to the scene size: a 1 mm scene with
// moving robots is fine, and far-away coordinates with no motion are not.
TEST(ValidationTest, ObservabilityIsScaleInvariant) {
  Measurements ms = ValidMeasurements();
  for (RangeMeasurement& m : ms) {
    m.u *= 1e-3;
    m.v *= 1e-3;
    m.range *= 1e-3;
    m.sigma *= 1e-3;
  }
  EXPECT_TRUE(ValidateAll(ms, true).ok());
  Measurements far = ValidMeasurements();
  for (RangeMeasurement& m : far) m.u = Eigen::Vector2d(1e4, 1e4);
  EXPECT_EQ(CheckRotationObservable(far).code(), StatusCode::kUnobservable);
}

struct BadCovarianceCase {
  const char* name;
  std::function<Eigen::MatrixXd(int n)> make;
  const char* message_contains;
};

std::vector<BadCovarianceCase> BadCovarianceCases() {
  return {
      {"empty", [](int) { return Eigen::MatrixXd(); }, "expected 5 x 5"},
      {"too_small",
       [](int n) { return Eigen::MatrixXd::Identity(n - 1, n - 1); },
       "expected 5 x 5"},
      {"not_square", [](int n) { return Eigen::MatrixXd::Identity(n, n + 1); },
       "expected 5 x 5"},
      {"nan",
       [](int n) {
         Eigen::MatrixXd R = 0.01 * Eigen::MatrixXd::Identity(n, n);
         R(1, 3) = R(3, 1) = kNaN;
         return R;
       },
       "range_covariance[1][3]"},
      {"inf_diagonal",
       [](int n) {
         Eigen::MatrixXd R = 0.01 * Eigen::MatrixXd::Identity(n, n);
         R(2, 2) = kInf;
         return R;
       },
       "range_covariance[2][2]"},
      {"not_symmetric",
       [](int n) {
         Eigen::MatrixXd R = 0.01 * Eigen::MatrixXd::Identity(n, n);
         R(0, 4) = 0.001;
         return R;
       },
       "not symmetric"},
      {"indefinite",
       [](int n) {
         Eigen::MatrixXd R = 0.01 * Eigen::MatrixXd::Identity(n, n);
         R(1, 2) = R(2, 1) = 0.02;
         return R;
       },
       "not positive definite"},
      {"zero_variance",
       [](int n) {
         Eigen::MatrixXd R = 0.01 * Eigen::MatrixXd::Identity(n, n);
         R(3, 3) = 0.0;
         return R;
       },
       "not positive definite"},
      {"negative_definite",
       [](int n) {
         return Eigen::MatrixXd(-0.01 * Eigen::MatrixXd::Identity(n, n));
       },
       "not positive definite"},
  };
}

TEST(ValidationTest, BadCovariance) {
  for (const BadCovarianceCase& c : BadCovarianceCases()) {
    SCOPED_TRACE(c.name);
    const Status s = ValidateRangeCovariance(c.make(5), 5);
    EXPECT_EQ(s.code(), StatusCode::kInvalidArgument) << s.ToString();
    EXPECT_NE(s.message().find(c.message_contains), std::string::npos)
        << s.message();
    EXPECT_NE(s.message().find("range_covariance"), std::string::npos)
        << s.message();
  }
}

// SolveSdWls reports the same statuses instead of aborting.
TEST(SolverValidationTest, DiagonalReturnsValidationStatus) {
  for (const BadMeasurementCase& c : BadMeasurementCases()) {
    SCOPED_TRACE(c.name);
    Measurements ms = ValidMeasurements();
    c.corrupt(&ms);
    const SdWlsResult r = SolveSdWls(ms);
    EXPECT_EQ(r.status.code(), c.code) << r.status.ToString();
    EXPECT_NE(r.status.message().find(c.message_contains), std::string::npos)
        << r.status.message();
    EXPECT_TRUE(r.stationary_points.empty());
  }
}

TEST(SolverValidationTest, FullCovarianceReturnsValidationStatus) {
  for (const BadMeasurementCase& c : BadMeasurementCases()) {
    SCOPED_TRACE(c.name);
    Measurements ms = ValidMeasurements();
    c.corrupt(&ms);
    const int n = static_cast<int>(ms.size());
    const SdWlsResult r =
        SolveSdWls(ms, 0.0025 * Eigen::MatrixXd::Identity(n, n));
    if (c.sigma_only) {
      // The sigmas are ignored when a covariance is given.
      EXPECT_TRUE(r.status.ok()) << r.status.ToString();
    } else {
      EXPECT_EQ(r.status.code(), c.code) << r.status.ToString();
      EXPECT_NE(r.status.message().find(c.message_contains), std::string::npos)
          << r.status.message();
    }
  }
  for (const BadCovarianceCase& c : BadCovarianceCases()) {
    SCOPED_TRACE(c.name);
    const SdWlsResult r = SolveSdWls(ValidMeasurements(), c.make(5));
    EXPECT_EQ(r.status.code(), StatusCode::kInvalidArgument)
        << r.status.ToString();
    EXPECT_NE(r.status.message().find(c.message_contains), std::string::npos)
        << r.status.message();
  }
}

TEST(SolverValidationTest, BadOptions) {
  std::vector<std::pair<const char*, std::function<void(SdWlsOptions*)>>>
      cases = {
          {"negative_polish",
           [](SdWlsOptions* o) { o->max_polish_iterations = -1; }},
          {"nan_real_tol",
           [](SdWlsOptions* o) { o->real_root_tolerance = kNaN; }},
          {"zero_real_tol",
           [](SdWlsOptions* o) { o->real_root_tolerance = 0.0; }},
          {"negative_dup_tol",
           [](SdWlsOptions* o) { o->duplicate_tolerance = -1e-7; }},
      };
  std::string error;
  EXPECT_TRUE(SdWlsOptions().IsValid(&error)) << error;
  for (const auto& c : cases) {
    SCOPED_TRACE(c.first);
    SdWlsOptions options;
    c.second(&options);
    error.clear();
    EXPECT_FALSE(options.IsValid(&error));
    EXPECT_FALSE(error.empty());
    const SdWlsResult r = SolveSdWls(ValidMeasurements(), options);
    EXPECT_EQ(r.status.code(), StatusCode::kInvalidArgument)
        << r.status.ToString();
  }
}

}  // namespace
}  // namespace rangepose
