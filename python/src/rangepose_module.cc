// rangepose._rangepose: the Python binding (pybind11, numpy).
//
// Arrays in are converted to contiguous float64 copies (lists, float32 and
// strided arrays are accepted); a wrong shape is a ValueError naming the
// argument and the expected shape. The library's statuses map as follows:
// invalid argument -> ValueError (the message names the field and index,
// with the Python argument names); ok, ambiguous, unobservable and
// solver_failure -> results (status as the CLI's words); internal ->
// RuntimeError. The GIL is released while a solver runs.
#include <ceres/types.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <regex>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "estimate_io.h"
#include "json_io.h"
#include "rangepose/core/status.h"
#include "rangepose/core/types.h"
#include "rangepose/globalinit/linear_five_distance.h"
#include "rangepose/globalinit/sdwls_solver.h"
#include "rangepose/solvers/estimator.h"
#include "rangepose/solvers/team_estimator.h"
#include "solve.h"

#ifndef RANGEPOSE_VERSION
#define RANGEPOSE_VERSION "unknown"
#endif

namespace py = pybind11;

namespace rangepose {
namespace python {
namespace {

using Array = py::array_t<double, py::array::c_style | py::array::forcecast>;

// "measurements[3].sigma" -> "sigmas[3]", and so on: the library names the
// fields of its JSON input; Python callers pass one array per field.
std::string PythonNames(const std::string& message) {
  static const std::regex kField(
      R"(measurements\[(\d+)\]\.(u|v|range|sigma|pose1|pose2|odom1_cov|odom2_cov)\b)");
  std::string out;
  auto begin = std::sregex_iterator(message.begin(), message.end(), kField);
  std::size_t last = 0;
  for (auto it = begin; it != std::sregex_iterator(); ++it) {
    const std::smatch& m = *it;
    out.append(message, last, static_cast<std::size_t>(m.position()) - last);
    std::string field = m[2].str();
    if (field == "range" || field == "sigma") field += "s";
    out += field + "[" + m[1].str() + "]";
    last = static_cast<std::size_t>(m.position() + m.length());
  }
  out.append(message, last, std::string::npos);
  return out;
}

[[noreturn]] void ThrowValueError(const std::string& message) {
  throw py::value_error(message);
}

// Raises for the statuses that are not results.
void RaiseIfError(const Status& status) {
  if (status.code() == StatusCode::kInvalidArgument) {
    ThrowValueError(PythonNames(status.message()));
  }
  if (status.code() == StatusCode::kInternal) {
    throw std::runtime_error("rangepose internal error: " + status.message());
  }
}

std::string StatusWord(const Status& status) {
  return StatusCodeName(status.code());
}

std::string ShapeString(const Array& a) {
  std::string s = "(";
  for (py::ssize_t d = 0; d < a.ndim(); ++d) {
    if (d > 0) s += ", ";
    s += std::to_string(a.shape(d));
  }
  if (a.ndim() == 1) s += ",";
  return s + ")";
}

// `obj` as a float64 array of the given shape (-1: any size, stored in *n
// when *n < 0, else must equal *n).
Array ToArray(const py::handle& obj, const char* name,
              const std::vector<py::ssize_t>& shape, py::ssize_t* n) {
  Array a = Array::ensure(obj);
  if (!a) {
    ThrowValueError(std::string(name) + ": expected an array of numbers (got " +
                    py::str(py::type::handle_of(obj)).cast<std::string>() +
                    ")");
  }
  bool ok = a.ndim() == static_cast<py::ssize_t>(shape.size());
  for (std::size_t d = 0; ok && d < shape.size(); ++d) {
    const py::ssize_t want = shape[d] >= 0 ? shape[d] : *n;
    if (want >= 0 && a.shape(static_cast<py::ssize_t>(d)) != want) ok = false;
  }
  if (!ok) {
    std::string expected = "(";
    for (std::size_t d = 0; d < shape.size(); ++d) {
      if (d > 0) expected += ", ";
      if (shape[d] >= 0) {
        expected += std::to_string(shape[d]);
      } else {
        expected += "N";
        if (*n >= 0) expected += " = " + std::to_string(*n);
      }
    }
    if (shape.size() == 1) expected += ",";
    expected += ")";
    ThrowValueError(std::string(name) + ": expected shape " + expected +
                    ", got " + ShapeString(a));
  }
  for (std::size_t d = 0; d < shape.size(); ++d) {
    if (shape[d] < 0 && *n < 0) *n = a.shape(static_cast<py::ssize_t>(d));
  }
  return a;
}

py::array_t<double> Vector3(double a, double b, double c) {
  py::array_t<double> out(3);
  double* p = out.mutable_data();
  p[0] = a;
  p[1] = b;
  p[2] = c;
  return out;
}

py::array_t<double> PoseArray(const Pose2& pose) {
  return Vector3(pose.x, pose.y, pose.theta);
}

py::array_t<double> Matrix3(const Eigen::Matrix3d& m) {
  py::array_t<double> out({3, 3});
  auto r = out.mutable_unchecked<2>();
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) r(i, j) = m(i, j);
  }
  return out;
}

py::object OptionalMatrix3(bool has, const Eigen::Matrix3d& m) {
  if (!has) return py::none();
  return Matrix3(m);
}

// K x 4 (x, y, theta, cost) and K flags.
template <typename Points>
py::array_t<double> PointsArray(const Points& points) {
  py::array_t<double> out(
      {static_cast<py::ssize_t>(points.size()), static_cast<py::ssize_t>(4)});
  auto r = out.mutable_unchecked<2>();
  for (std::size_t k = 0; k < points.size(); ++k) {
    const auto i = static_cast<py::ssize_t>(k);
    r(i, 0) = points[k].pose.x;
    r(i, 1) = points[k].pose.y;
    r(i, 2) = points[k].pose.theta;
    r(i, 3) = points[k].cost;
  }
  return out;
}

template <typename Points>
py::array_t<bool> MinimumFlags(const Points& points) {
  py::array_t<bool> out(static_cast<py::ssize_t>(points.size()));
  bool* p = out.mutable_data();
  for (std::size_t k = 0; k < points.size(); ++k) p[k] = points[k].is_minimum;
  return out;
}

// ---------------------------------------------------------------- inputs

struct RangeInput {
  std::vector<RangeMeasurement> measurements;
  bool has_range_covariance = false;
  Eigen::MatrixXd range_covariance;
};

// ranges (N,), sigmas (N,) or a scalar or None, range_covariance (N, N) or
// None. u, v are filled in later.
RangeInput ReadRanges(const py::handle& ranges, const py::handle& sigmas,
                      const py::handle& range_covariance, py::ssize_t* n) {
  RangeInput in;
  const Array z = ToArray(ranges, "ranges", {-1}, n);
  in.measurements.resize(static_cast<std::size_t>(*n));
  for (py::ssize_t i = 0; i < *n; ++i) {
    in.measurements[static_cast<std::size_t>(i)].range = z.at(i);
  }
  if (!sigmas.is_none()) {
    Array s = Array::ensure(sigmas);
    if (s && s.ndim() == 0) {
      for (RangeMeasurement& m : in.measurements) m.sigma = *s.data();
    } else {
      s = ToArray(sigmas, "sigmas", {-1}, n);
      for (py::ssize_t i = 0; i < *n; ++i) {
        in.measurements[static_cast<std::size_t>(i)].sigma = s.at(i);
      }
    }
  }
  if (!range_covariance.is_none()) {
    const Array r = ToArray(range_covariance, "range_covariance", {-1, -1}, n);
    in.has_range_covariance = true;
    in.range_covariance =
        Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic,
                                       Eigen::RowMajor>>(r.data(), *n, *n);
  } else if (sigmas.is_none()) {
    ThrowValueError(
        "sigmas: required unless range_covariance is given (the standard "
        "deviation of each range, metres)");
  }
  return in;
}

void ReadPositions(const py::handle& obj, const char* name, py::ssize_t* n,
                   std::vector<RangeMeasurement>* ms, bool robot1) {
  const Array a = ToArray(obj, name, {-1, 2}, n);
  for (py::ssize_t i = 0; i < *n; ++i) {
    Eigen::Vector2d& p = robot1 ? (*ms)[static_cast<std::size_t>(i)].u
                                : (*ms)[static_cast<std::size_t>(i)].v;
    p = Eigen::Vector2d(a.at(i, 0), a.at(i, 1));
  }
}

// Robot k's poses (N, 3): positions must agree with u (or v) when given.
void ReadPoses(const py::handle& obj, const char* name,
               const char* position_name, bool has_positions, py::ssize_t* n,
               cli::Problem* problem, bool robot1) {
  const Array a = ToArray(obj, name, {-1, 3}, n);
  for (py::ssize_t i = 0; i < *n; ++i) {
    const auto k = static_cast<std::size_t>(i);
    const Pose2 pose{a.at(i, 0), a.at(i, 1), a.at(i, 2)};
    RangeMeasurement& m = problem->measurements[k];
    Eigen::Vector2d& position = robot1 ? m.u : m.v;
    cli::MeasurementOdometry& odo = problem->odometry[k];
    (robot1 ? odo.pose1 : odo.pose2) = pose;
    (robot1 ? odo.has_pose1 : odo.has_pose2) = true;
    if (has_positions) {
      const Eigen::Vector2d t = pose.translation();
      const double tol = 1e-9 * std::max(1.0, t.cwiseAbs().maxCoeff());
      if (!((t - position).cwiseAbs().maxCoeff() <= tol)) {
        ThrowValueError(std::string(name) + "[" + std::to_string(i) +
                        "]'s x, y disagrees with " + position_name + "[" +
                        std::to_string(i) +
                        "]: the pose's position is the position; give one "
                        "of them or make them equal");
      }
    } else {
      position = pose.translation();
    }
  }
}

// Increment covariances (N, 3, 3); row 0 is ignored.
void ReadOdometryCovariances(const py::handle& obj, const char* name,
                             py::ssize_t* n, cli::Problem* problem,
                             bool robot1) {
  const Array a = ToArray(obj, name, {-1, 3, 3}, n);
  for (py::ssize_t i = 1; i < *n; ++i) {
    cli::MeasurementOdometry& odo =
        problem->odometry[static_cast<std::size_t>(i)];
    Eigen::Matrix3d cov;
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) cov(r, c) = a.at(i, r, c);
    }
    (robot1 ? odo.odom1_cov : odo.odom2_cov) = cov;
    (robot1 ? odo.has_odom1_cov : odo.has_odom2_cov) = true;
  }
}

// The problem from the arguments of solve_sdwls / solve_linear.
RangeInput ReadStaticProblem(const py::handle& u, const py::handle& v,
                             const py::handle& ranges, const py::handle& sigmas,
                             const py::handle& range_covariance) {
  py::ssize_t n = -1;
  RangeInput in = ReadRanges(ranges, sigmas, range_covariance, &n);
  ReadPositions(u, "u", &n, &in.measurements, true);
  ReadPositions(v, "v", &n, &in.measurements, false);
  return in;
}

// ---------------------------------------------------------------- results

struct SdWlsPyResult {
  SdWlsResult result;
};

struct LinearPyResult {
  LinearFiveDistanceResult result;
};

struct EstimatePyResult {
  EstimateResult result;
};

SdWlsPyResult SolveSdWlsPy(const py::handle& u, const py::handle& v,
                           const py::handle& ranges, const py::handle& sigmas,
                           const py::handle& range_covariance) {
  const RangeInput in =
      ReadStaticProblem(u, v, ranges, sigmas, range_covariance);
  SdWlsPyResult out;
  {
    py::gil_scoped_release release;
    out.result = in.has_range_covariance
                     ? SolveSdWls(in.measurements, in.range_covariance)
                     : SolveSdWls(in.measurements);
  }
  RaiseIfError(out.result.status);
  return out;
}

LinearPyResult SolveLinearPy(const py::handle& u, const py::handle& v,
                             const py::handle& ranges,
                             const py::handle& sigmas) {
  const RangeInput in = ReadStaticProblem(u, v, ranges, sigmas, py::none());
  LinearPyResult out;
  {
    py::gil_scoped_release release;
    out.result = SolveLinearFiveDistance(in.measurements);
  }
  RaiseIfError(out.result.status);
  return out;
}

RobustLossType ParseLoss(const py::handle& loss) {
  if (loss.is_none()) return RobustLossType::kNone;
  if (!py::isinstance<py::str>(loss)) {
    ThrowValueError("loss: expected None, \"huber\" or \"cauchy\"");
  }
  const std::string name = loss.cast<std::string>();
  if (name == "none") return RobustLossType::kNone;
  if (name == "huber") return RobustLossType::kHuber;
  if (name == "cauchy") return RobustLossType::kCauchy;
  ThrowValueError("loss: expected None, \"huber\" or \"cauchy\", got \"" +
                  name + "\"");
}

EstimatePyResult EstimatePy(
    const py::handle& ranges, const py::handle& sigmas, const py::handle& u,
    const py::handle& v, const py::handle& pose1, const py::handle& pose2,
    const py::handle& odom1_cov, const py::handle& odom2_cov,
    const py::handle& range_covariance, const std::string& init,
    const py::handle& initial_pose, bool refine, const py::handle& loss,
    double loss_scale, bool outlier_rejection, bool covariance,
    bool second_pass) {
  py::ssize_t n = -1;
  RangeInput in = ReadRanges(ranges, sigmas, range_covariance, &n);
  cli::Problem problem;
  problem.measurements = std::move(in.measurements);
  problem.has_range_covariance = in.has_range_covariance;
  problem.range_covariance = std::move(in.range_covariance);
  problem.odometry.resize(problem.measurements.size());
  if (u.is_none() && pose1.is_none()) {
    ThrowValueError("u: required (robot 1's positions, N x 2), or pose1");
  }
  if (v.is_none() && pose2.is_none()) {
    ThrowValueError("v: required (robot 2's positions, N x 2), or pose2");
  }
  if (!u.is_none()) ReadPositions(u, "u", &n, &problem.measurements, true);
  if (!v.is_none()) ReadPositions(v, "v", &n, &problem.measurements, false);
  if (!pose1.is_none()) {
    ReadPoses(pose1, "pose1", "u", !u.is_none(), &n, &problem, true);
  }
  if (!pose2.is_none()) {
    ReadPoses(pose2, "pose2", "v", !v.is_none(), &n, &problem, false);
  }
  if (!odom1_cov.is_none()) {
    ReadOdometryCovariances(odom1_cov, "odom1_cov", &n, &problem, true);
  }
  if (!odom2_cov.is_none()) {
    ReadOdometryCovariances(odom2_cov, "odom2_cov", &n, &problem, false);
  }

  EstimationProblem estimation;
  RaiseIfError(cli::ToEstimationProblem(problem, &estimation));

  cli::RefineOptions refinement;
  refinement.loss = ParseLoss(loss);
  refinement.loss_scale = loss_scale;
  refinement.compute_covariance = covariance;
  refinement.second_pass = second_pass;
  refinement.outlier_rejection = outlier_rejection;
  InitializerType initializer = InitializerType::kSdWls;
  if (init == "linear") {
    initializer = InitializerType::kLinear;
  } else if (init == "given") {
    initializer = InitializerType::kGiven;
  } else if (init != "sdwls") {
    ThrowValueError(
        "init: expected \"sdwls\", \"linear\" or \"given\", got \"" + init +
        "\"");
  }
  EstimatorOptions options = cli::ToEstimatorOptions(initializer, refinement);
  options.refine = refine;
  if (initializer == InitializerType::kGiven) {
    if (initial_pose.is_none()) {
      ThrowValueError(
          "initial_pose: required with init=\"given\" ([x, y, "
          "theta] of frame {2} in frame {1})");
    }
    py::ssize_t three = 3;
    const Array p = ToArray(initial_pose, "initial_pose", {-1}, &three);
    options.initial_pose = Pose2{p.at(0), p.at(1), p.at(2)};
  } else if (!initial_pose.is_none()) {
    ThrowValueError("initial_pose: only used with init=\"given\"");
  }

  EstimatePyResult out;
  {
    py::gil_scoped_release release;
    out.result = Estimate(estimation, options);
  }
  RaiseIfError(out.result.status);
  return out;
}

// estimate_json's core: the CLI on a document. Returns (output JSON text,
// status word, message); raises on bad input or an internal error.
py::tuple SolveJsonPy(const std::string& text, const std::string& init,
                      bool refine, const py::handle& loss, double loss_scale,
                      bool outlier_rejection, bool covariance,
                      bool second_pass) {
  cli::SolveOptions options;
  if (init == "linear") {
    options.initializer = InitializerType::kLinear;
  } else if (init != "sdwls") {
    ThrowValueError("init: expected \"sdwls\" or \"linear\", got \"" + init +
                    "\"");
  }
  options.refine = refine;
  options.refinement.loss = ParseLoss(loss);
  if (!(std::isfinite(loss_scale) && loss_scale > 0.0)) {
    ThrowValueError("loss_scale: must be a finite number > 0 (sigmas)");
  }
  options.refinement.loss_scale = loss_scale;
  options.refinement.compute_covariance = covariance;
  options.refinement.second_pass = second_pass;
  options.refinement.outlier_rejection = outlier_rejection;
  std::string json;
  Status status;
  {
    py::gil_scoped_release release;
    status = cli::SolveDocument(text, options, &json);
  }
  if (status.code() == StatusCode::kInvalidArgument) {
    throw py::value_error(status.message());
  }
  RaiseIfError(status);
  return py::make_tuple(json, StatusWord(status), status.message());
}

// ---------------------------------------------------------------- teams

struct TeamPyResult {
  TeamResult result;
};

// robots: ids, poses (K x 3 each), increment covariances ((K-1) x 3 x 3
// each, or None for K = 1); ranges: R x 6 (robot, node, robot, node,
// range, sigma) with robot indices into the robots.
TeamPyResult EstimateTeamPy(const std::vector<std::string>& ids,
                            const py::list& poses,
                            const py::list& increment_covariances,
                            const py::handle& ranges, int reference,
                            bool covariance, int min_pair_ranges) {
  TeamProblem problem;
  if (static_cast<size_t>(py::len(poses)) != ids.size() ||
      static_cast<size_t>(py::len(increment_covariances)) != ids.size()) {
    ThrowValueError(
        "robots: ids, poses and increment_covariances differ in "
        "length");
  }
  for (std::size_t r = 0; r < ids.size(); ++r) {
    TeamRobot robot;
    robot.id = ids[r];
    const std::string name = "robots[" + std::to_string(r) + "]";
    py::ssize_t n = -1;
    const Array p = ToArray(poses[r], (name + ".poses").c_str(), {-1, 3}, &n);
    if (n < 1) ThrowValueError(name + ".poses: needs at least one pose");
    for (py::ssize_t k = 0; k < n; ++k) {
      robot.odometry.poses.push_back({p.at(k, 0), p.at(k, 1), p.at(k, 2)});
    }
    const py::handle c = increment_covariances[r];
    if (c.is_none()) {
      if (n > 1) {
        ThrowValueError(name + ".increment_covariances: needed, shape (" +
                        std::to_string(n - 1) + ", 3, 3)");
      }
    } else {
      py::ssize_t increments = n - 1;
      const Array a = ToArray(c, (name + ".increment_covariances").c_str(),
                              {-1, 3, 3}, &increments);
      for (py::ssize_t k = 0; k < increments; ++k) {
        Eigen::Matrix3d m;
        for (int i = 0; i < 3; ++i) {
          for (int j = 0; j < 3; ++j) m(i, j) = a.at(k, i, j);
        }
        robot.odometry.increment_covariances.push_back(m);
      }
    }
    problem.robots.push_back(std::move(robot));
  }
  py::ssize_t num_ranges = -1;
  const Array g = ToArray(ranges, "ranges", {-1, 6}, &num_ranges);
  const double m = static_cast<double>(ids.size());
  for (py::ssize_t i = 0; i < num_ranges; ++i) {
    const std::string name = "ranges[" + std::to_string(i) + "]";
    const char* columns[4] = {"from robot", "from node", "to robot", "to node"};
    int index[4];
    for (int c = 0; c < 4; ++c) {
      const double x = g.at(i, c);
      const double bound = c % 2 == 0 ? m : 2147483647.0;
      if (!(x == std::floor(x) && x >= 0.0 && x < bound)) {
        ThrowValueError(name + ", column " + std::to_string(c) + " (" +
                        columns[c] + "): expected an integer index" +
                        (c % 2 == 0 ? " into robots (0.." +
                                          std::to_string(ids.size() - 1) + ")"
                                    : std::string(" >= 0")));
      }
      index[c] = static_cast<int>(x);
    }
    TeamRange range;
    range.robot_a = index[0];
    range.node_a = index[1];
    range.robot_b = index[2];
    range.node_b = index[3];
    range.range = g.at(i, 4);
    range.sigma = g.at(i, 5);
    problem.ranges.push_back(range);
  }
  TeamOptions options;
  options.reference = reference;
  options.compute_covariance = covariance;
  options.min_pair_ranges = min_pair_ranges;
  TeamPyResult out;
  {
    py::gil_scoped_release release;
    out.result = EstimateTeam(problem, options);
  }
  RaiseIfError(out.result.status);
  return out;
}

py::array_t<double> PosesArray(const std::vector<Pose2>& poses) {
  py::array_t<double> out(
      {static_cast<py::ssize_t>(poses.size()), static_cast<py::ssize_t>(3)});
  auto a = out.mutable_unchecked<2>();
  for (std::size_t k = 0; k < poses.size(); ++k) {
    const auto i = static_cast<py::ssize_t>(k);
    a(i, 0) = poses[k].x;
    a(i, 1) = poses[k].y;
    a(i, 2) = poses[k].theta;
  }
  return out;
}

std::string PoseRepr(const Pose2& p) {
  return "[" + std::to_string(p.x) + ", " + std::to_string(p.y) + ", " +
         std::to_string(p.theta) + "]";
}

}  // namespace
}  // namespace python
}  // namespace rangepose

PYBIND11_MODULE(_rangepose, m) {
  using namespace rangepose;
  using namespace rangepose::python;
  m.doc() =
      "Relative planar pose of two robots from robot-to-robot ranges and "
      "odometry (compiled core of the rangepose package).";
  m.attr("__version__") = RANGEPOSE_VERSION;

  py::class_<SdWlsPyResult>(m, "SdWlsResult",
                            "The global minimum of the SD-WLS cost (13) and "
                            "every real stationary point.")
      .def_property_readonly(
          "status",
          [](const SdWlsPyResult& r) { return StatusWord(r.result.status); },
          "\"ok\", \"unobservable\" or \"solver_failure\".")
      .def_property_readonly(
          "message",
          [](const SdWlsPyResult& r) { return r.result.status.message(); },
          "Why, when the status is not \"ok\" (else empty).")
      .def_property_readonly(
          "pose",
          [](const SdWlsPyResult& r) { return PoseArray(r.result.pose); },
          "[x, y, theta] of frame {2} in frame {1}: the global minimum "
          "(valid when status is \"ok\").")
      .def_property_readonly(
          "cost", [](const SdWlsPyResult& r) { return r.result.cost; },
          "The SD-WLS cost (13) at pose.")
      .def_property_readonly(
          "stationary_points",
          [](const SdWlsPyResult& r) {
            return PointsArray(r.result.stationary_points);
          },
          "K x 4 array (x, y, theta, cost): every real stationary point of "
          "(13), lowest cost first.")
      .def_property_readonly(
          "is_minimum",
          [](const SdWlsPyResult& r) {
            return MinimumFlags(r.result.stationary_points);
          },
          "K booleans: whether each stationary point is a local minimum.")
      .def_property_readonly(
          "num_complex_solutions",
          [](const SdWlsPyResult& r) { return r.result.num_complex_solutions; },
          "Solutions of (14), real or not (28 when the solve succeeded).")
      .def("__repr__", [](const SdWlsPyResult& r) {
        return "SdWlsResult(status='" + StatusWord(r.result.status) +
               "', pose=" + PoseRepr(r.result.pose) +
               ", cost=" + std::to_string(r.result.cost) + ", " +
               std::to_string(r.result.stationary_points.size()) +
               " stationary points)";
      });

  py::class_<LinearPyResult>(m, "LinearResult",
                             "The linear 5-distance estimate (Zhou and "
                             "Roumeliotis).")
      .def_property_readonly(
          "status",
          [](const LinearPyResult& r) { return StatusWord(r.result.status); },
          "\"ok\", \"unobservable\" or \"solver_failure\".")
      .def_property_readonly(
          "message",
          [](const LinearPyResult& r) { return r.result.status.message(); },
          "Why, when the status is not \"ok\" (else empty).")
      .def_property_readonly(
          "pose",
          [](const LinearPyResult& r) { return PoseArray(r.result.pose); },
          "[x, y, theta] of frame {2} in frame {1}.")
      .def_property_readonly(
          "condition_number",
          [](const LinearPyResult& r) { return r.result.condition_number; },
          "Condition number of the 5 x 5 solve (large: weak geometry).")
      .def("__repr__", [](const LinearPyResult& r) {
        return "LinearResult(status='" + StatusWord(r.result.status) +
               "', pose=" + PoseRepr(r.result.pose) + ")";
      });

  py::class_<EstimateMinimum>(m, "Minimum",
                              "One local minimum of the refined cost (5).")
      .def_property_readonly(
          "pose", [](const EstimateMinimum& r) { return PoseArray(r.pose); },
          "[x, y, theta].")
      .def_readonly("cost", &EstimateMinimum::cost,
                    "(5): 1/2 sum of squared whitened residuals.")
      .def_property_readonly(
          "covariance",
          [](const EstimateMinimum& r) {
            return OptionalMatrix3(r.has_covariance, r.covariance);
          },
          "3 x 3 covariance of (x, y, theta), or None.")
      .def("__repr__", [](const EstimateMinimum& r) {
        return "Minimum(pose=" + PoseRepr(r.pose) +
               ", cost=" + std::to_string(r.cost) + ")";
      });

  py::class_<EstimateStage>(m, "Stage", "One step of the pipeline, in order.")
      .def_readonly("name", &EstimateStage::name,
                    "\"outlier_rejection\", \"sdwls\", \"heading_grid\", "
                    "\"linear\", \"given\", \"sdwls_relinearized\" or "
                    "\"refine\".")
      .def_property_readonly(
          "pose", [](const EstimateStage& s) { return PoseArray(s.pose); },
          "[x, y, theta] after the stage.")
      .def_readonly("cost", &EstimateStage::cost,
                    "The stage's own cost (docs/format.md, \"Stages\").")
      .def_property_readonly(
          "candidates",
          [](const EstimateStage& s) { return PointsArray(s.candidates); },
          "K x 4 (x, y, theta, cost): the SD-WLS stationary points or "
          "heading-grid fits, lowest cost first (empty for other stages).")
      .def_property_readonly(
          "candidate_is_minimum",
          [](const EstimateStage& s) { return MinimumFlags(s.candidates); },
          "K booleans: whether each candidate is a local minimum.")
      .def_readonly("seconds", &EstimateStage::seconds,
                    "Wall-clock time of the stage.")
      .def("__repr__", [](const EstimateStage& s) {
        return "Stage(name='" + s.name + "', pose=" + PoseRepr(s.pose) +
               ", cost=" + std::to_string(s.cost) + ")";
      });

  py::class_<EstimatePyResult>(m, "EstimateResult",
                               "The pipeline's answer: the pose of frame {2} "
                               "in frame {1} with its covariance.")
      .def_property_readonly(
          "status",
          [](const EstimatePyResult& r) { return StatusWord(r.result.status); },
          "\"ok\", \"ambiguous\", \"unobservable\" or \"solver_failure\".")
      .def_property_readonly(
          "message",
          [](const EstimatePyResult& r) { return r.result.status.message(); },
          "Why, when the status is not \"ok\" (else empty).")
      .def_property_readonly(
          "pose",
          [](const EstimatePyResult& r) { return PoseArray(r.result.pose); },
          "[x, y, theta] of frame {2} in frame {1} (the best minimum).")
      .def_property_readonly(
          "covariance",
          [](const EstimatePyResult& r) {
            return OptionalMatrix3(r.result.has_covariance,
                                   r.result.covariance);
          },
          "3 x 3 marginal covariance of (x, y, theta), or None (not "
          "computed, or unobservable).")
      .def_property_readonly(
          "cost", [](const EstimatePyResult& r) { return r.result.cost; },
          "The last stage's cost ((5) after refinement).")
      .def_property_readonly(
          "minima", [](const EstimatePyResult& r) { return r.result.minima; },
          "The refined local minima that explain the data, best first: one "
          "when ok, two or more when ambiguous.")
      .def_property_readonly(
          "outliers",
          [](const EstimatePyResult& r) {
            py::array_t<std::int64_t> out(
                static_cast<py::ssize_t>(r.result.outliers.size()));
            std::int64_t* p = out.mutable_data();
            for (std::size_t k = 0; k < r.result.outliers.size(); ++k) {
              p[k] = r.result.outliers[k];
            }
            return out;
          },
          "Indices (ascending) of the ranges rejected as outliers.")
      .def_property_readonly(
          "whitened_residuals",
          [](const EstimatePyResult& r) {
            py::array_t<double> out(
                static_cast<py::ssize_t>(r.result.ranges.size()));
            double* p = out.mutable_data();
            for (std::size_t k = 0; k < r.result.ranges.size(); ++k) {
              p[k] = r.result.ranges[k].whitened_residual;
            }
            return out;
          },
          "N values (|p + C v - u| - z) / sigma at the answer, one per input "
          "range (u, v from the refined chains with odometry); empty when "
          "there is no answer.")
      .def_property_readonly(
          "inliers",
          [](const EstimatePyResult& r) {
            py::array_t<bool> out(
                static_cast<py::ssize_t>(r.result.ranges.size()));
            bool* p = out.mutable_data();
            for (std::size_t k = 0; k < r.result.ranges.size(); ++k) {
              p[k] = r.result.ranges[k].inlier;
            }
            return out;
          },
          "N booleans: False for the ranges rejected as outliers.")
      .def_property_readonly(
          "refined_poses",
          [](const EstimatePyResult& r) -> py::object {
            if (!r.result.refined_chains) return py::none();
            py::list chains;
            for (const std::vector<Pose2>& chain : *r.result.refined_chains) {
              py::array_t<double> out({static_cast<py::ssize_t>(chain.size()),
                                       static_cast<py::ssize_t>(3)});
              auto a = out.mutable_unchecked<2>();
              for (std::size_t k = 0; k < chain.size(); ++k) {
                const auto i = static_cast<py::ssize_t>(k);
                a(i, 0) = chain[k].x;
                a(i, 1) = chain[k].y;
                a(i, 2) = chain[k].theta;
              }
              chains.append(out);
            }
            return py::tuple(chains);
          },
          "With odometry and refine: (pose1, pose2), each robot's refined "
          "poses at the N range times (N x 3, robot 1 in {1}, robot 2 in "
          "{2}); None otherwise.")
      .def_property_readonly(
          "loss",
          [](const EstimatePyResult& r) -> py::object {
            switch (r.result.loss) {
              case RobustLossType::kHuber:
                return py::str("huber");
              case RobustLossType::kCauchy:
                return py::str("cauchy");
              case RobustLossType::kNone:
                break;
            }
            return py::none();
          },
          "The robust loss the refinement used (None, \"huber\" or "
          "\"cauchy\"; the pipeline adds Huber when it rejected ranges "
          "without odometry).")
      .def_property_readonly(
          "loss_scale",
          [](const EstimatePyResult& r) { return r.result.loss_scale; },
          "Scale of `loss`, in sigmas.")
      .def_property_readonly(
          "stages", [](const EstimatePyResult& r) { return r.result.stages; },
          "The pipeline's stages in the order run.")
      .def_property_readonly(
          "iterations",
          [](const EstimatePyResult& r) { return r.result.iterations; },
          "Ceres iterations of the refinement.")
      .def_property_readonly(
          "termination",
          [](const EstimatePyResult& r) {
            return std::string(
                ceres::TerminationTypeToString(r.result.termination));
          },
          "Ceres' termination type of the kept refinement, e.g. "
          "\"CONVERGENCE\".")
      .def_property_readonly(
          "information_eigenvalues",
          [](const EstimatePyResult& r) {
            const Eigen::Vector3d& e = r.result.information_eigenvalues;
            return Vector3(e(0), e(1), e(2));
          },
          "Eigenvalues (ascending) of the marginal information of robot 2's "
          "mean position (scaled by the ranges' RMS) and the heading: the "
          "basis of the observability check.")
      .def("__repr__", [](const EstimatePyResult& r) {
        return "EstimateResult(status='" + StatusWord(r.result.status) +
               "', pose=" + PoseRepr(r.result.pose) +
               ", cost=" + std::to_string(r.result.cost) + ")";
      });

  py::class_<TeamMinimum>(m, "TeamMinimum",
                          "One minimum of the joint team cost for one "
                          "robot's frame.")
      .def_property_readonly(
          "pose", [](const TeamMinimum& t) { return PoseArray(t.frame); },
          "[x, y, theta] of the robot's frame in the reference's.")
      .def_readonly("cost", &TeamMinimum::cost,
                    "The joint cost, 1/2 sum of squared whitened residuals.")
      .def_property_readonly(
          "covariance",
          [](const TeamMinimum& t) {
            return OptionalMatrix3(t.has_covariance, t.covariance);
          },
          "3 x 3 covariance of (x, y, theta), or None.")
      .def("__repr__", [](const TeamMinimum& t) {
        return "TeamMinimum(pose=" + PoseRepr(t.frame) +
               ", cost=" + std::to_string(t.cost) + ")";
      });

  py::class_<TeamRobotResult>(m, "TeamRobotResult", "One robot's answer.")
      .def_readonly("id", &TeamRobotResult::id)
      .def_property_readonly(
          "status",
          [](const TeamRobotResult& r) { return StatusWord(r.status); },
          "\"ok\", \"ambiguous\" or \"unobservable\".")
      .def_property_readonly(
          "message",
          [](const TeamRobotResult& r) { return r.status.message(); },
          "Why, when the status is not \"ok\".")
      .def_property_readonly(
          "pose",
          [](const TeamRobotResult& r) -> py::object {
            if (r.minima.empty()) return py::none();
            return PoseArray(r.frame);
          },
          "[x, y, theta] of its odometry frame in the reference's, or None "
          "when it has no estimate.")
      .def_property_readonly(
          "covariance",
          [](const TeamRobotResult& r) {
            return OptionalMatrix3(r.has_covariance, r.covariance);
          },
          "3 x 3 marginal covariance of (x, y, theta), or None.")
      .def_readonly("minima", &TeamRobotResult::minima,
                    "Best first; minima[0] is pose. Two or more when "
                    "ambiguous.")
      .def_property_readonly(
          "lost_direction",
          [](const TeamRobotResult& r) -> py::object {
            if (r.lost_direction.isZero()) return py::none();
            return Vector3(r.lost_direction(0), r.lost_direction(1),
                           r.lost_direction(2));
          },
          "Unobservable from a wide covariance: its widest direction in "
          "(x / L, y / L, theta); None otherwise.")
      .def_readonly("num_ranges", &TeamRobotResult::num_ranges,
                    "Its ranges in the joint problem.")
      .def_property_readonly(
          "poses", [](const TeamRobotResult& r) { return PosesArray(r.poses); },
          "K x 3: its refined node poses in its own frame (empty when "
          "unanswered).")
      .def("__repr__", [](const TeamRobotResult& r) {
        return "TeamRobotResult(id='" + r.id + "', status='" +
               StatusWord(r.status) + "', pose=" + PoseRepr(r.frame) + ")";
      });

  py::class_<TeamPyResult>(m, "TeamResult",
                           "Every robot's frame in the reference robot's "
                           "frame (rangepose::EstimateTeam).")
      .def_property_readonly(
          "status",
          [](const TeamPyResult& r) { return StatusWord(r.result.status); },
          "\"ok\"; \"unobservable\" when some robot is; else \"ambiguous\" "
          "when some robot is.")
      .def_property_readonly(
          "message",
          [](const TeamPyResult& r) { return r.result.status.message(); })
      .def_property_readonly(
          "reference",
          [](const TeamPyResult& r) {
            return r.result.robots[r.result.reference].id;
          },
          "The reference robot's id.")
      .def_property_readonly(
          "cost", [](const TeamPyResult& r) { return r.result.cost; },
          "The final joint cost.")
      .def_property_readonly(
          "robots", [](const TeamPyResult& r) { return r.result.robots; },
          "One TeamRobotResult per input robot, in input order (the "
          "reference included: ok, identity, zero covariance).")
      .def_property_readonly(
          "joint_covariance",
          [](const TeamPyResult& r) -> py::object {
            if (!r.result.has_joint_covariance) return py::none();
            const Eigen::MatrixXd& c = r.result.joint_covariance;
            py::array_t<double> out({static_cast<py::ssize_t>(c.rows()),
                                     static_cast<py::ssize_t>(c.cols())});
            auto a = out.mutable_unchecked<2>();
            for (Eigen::Index i = 0; i < c.rows(); ++i) {
              for (Eigen::Index j = 0; j < c.cols(); ++j) a(i, j) = c(i, j);
            }
            return out;
          },
          "3M x 3M covariance of all frames (robot r at rows 3r..3r+2), or "
          "None.")
      .def(
          "cross_covariance",
          [](const TeamPyResult& r, int a, int b) {
            const int m = static_cast<int>(r.result.robots.size());
            if (a < 0 || b < 0 || a >= m || b >= m) {
              ThrowValueError("cross_covariance: robot indices must be in 0.." +
                              std::to_string(m - 1));
            }
            return Matrix3(r.result.CrossCovariance(a, b));
          },
          py::arg("a"), py::arg("b"),
          "3 x 3 cross-covariance of the frames of robots a and b (indices; "
          "zero when unavailable).")
      .def_property_readonly(
          "pairs",
          [](const TeamPyResult& r) {
            py::list out;
            for (const TeamPairResult& p : r.result.pairs) {
              py::dict d;
              d["robots"] = py::make_tuple(r.result.robots[p.robot_a].id,
                                           r.result.robots[p.robot_b].id);
              d["num_ranges"] = p.num_ranges;
              d["solved"] = p.solved;
              d["weak"] = p.weak;
              d["dropped"] = p.dropped;
              d["pairwise_status"] =
                  p.pairwise_ran
                      ? py::object(py::str(StatusWord(p.pairwise_status)))
                      : py::object(py::none());
              out.append(d);
            }
            return out;
          },
          "Every pair with a range: dicts with robots, num_ranges, solved, "
          "weak, dropped, pairwise_status (None when not run).")
      .def_property_readonly(
          "stages",
          [](const TeamPyResult& r) {
            py::list out;
            for (const TeamStage& s : r.result.stages) {
              out.append(py::make_tuple(s.name, s.cost, s.seconds));
            }
            return out;
          },
          "(name, cost, seconds) of each stage in the order run.")
      .def("__repr__", [](const TeamPyResult& r) {
        return "TeamResult(status='" + StatusWord(r.result.status) +
               "', reference='" + r.result.robots[r.result.reference].id +
               "', robots=" + std::to_string(r.result.robots.size()) + ")";
      });

  m.def(
      "solve_sdwls", &SolveSdWlsPy, py::arg("u"), py::arg("v"),
      py::arg("ranges"), py::arg("sigmas") = py::none(),
      py::arg("range_covariance") = py::none(),
      R"doc(The global minimum of the SD-WLS cost (13), all stationary points at once.

u, v: N x 2 positions of robot 1 in frame {1} and robot 2 in frame {2} (m);
ranges: N distances (m); sigmas: N standard deviations (or one for all), or
range_covariance: N x N (replaces the sigmas). N >= 3.
Returns an SdWlsResult. Raises ValueError on bad input.)doc");
  m.def(
      "solve_linear", &SolveLinearPy, py::arg("u"), py::arg("v"),
      py::arg("ranges"), py::arg("sigmas"),
      R"doc(The linear 5-distance method (N >= 5); see solve_sdwls for the arguments.)doc");
  m.def("_estimate", &EstimatePy, py::arg("ranges"), py::arg("sigmas"),
        py::arg("u"), py::arg("v"), py::arg("pose1"), py::arg("pose2"),
        py::arg("odom1_cov"), py::arg("odom2_cov"), py::arg("range_covariance"),
        py::arg("init"), py::arg("initial_pose"), py::arg("refine"),
        py::arg("loss"), py::arg("loss_scale"), py::arg("outlier_rejection"),
        py::arg("covariance"), py::arg("second_pass"));
  m.def("_estimate_team", &EstimateTeamPy, py::arg("ids"), py::arg("poses"),
        py::arg("increment_covariances"), py::arg("ranges"),
        py::arg("reference"), py::arg("covariance"),
        py::arg("min_pair_ranges"));
  m.def("_solve_json", &SolveJsonPy, py::arg("text"), py::arg("init"),
        py::arg("refine"), py::arg("loss"), py::arg("loss_scale"),
        py::arg("outlier_rejection"), py::arg("covariance"),
        py::arg("second_pass"));
}
